/* A QEMU TCG plugin (host shared object) counting the guest instructions a
 * user-mode program executes: every translated block adds its instruction
 * count to one counter each time it runs (inline, no callback). At exit the
 * total is written to the file given as out=PATH (stderr without it);
 * prof=PATH also writes, per translated block's start address, the
 * instructions executed from there ("pc count" lines in hex and decimal;
 * scripts/bench-aarch64.sh maps them to functions with nm: a block never
 * spans a call or a return, so its start names its function).
 * make bench-aarch64 runs the per-tile benchmark under qemu-aarch64 with it
 * (mk/cross.mk, scripts/bench-aarch64.sh, docs/performance.md).
 * Debian's qemu-user is built with plugin support but ships no plugins and
 * no qemu-plugin.h, so the few entry points used are declared here from the
 * documented API (QEMU 4.2 to 8.x, plugin API version 1). One vCPU counter,
 * not atomic: run the program with one thread. */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

typedef uint64_t qemu_plugin_id_t;
typedef struct qemu_info_t qemu_info_t;
struct qemu_plugin_tb;
enum qemu_plugin_op { QEMU_PLUGIN_INLINE_ADD_U64 };
typedef void (*tb_trans_cb)(qemu_plugin_id_t id, struct qemu_plugin_tb *tb);
typedef void (*udata_cb)(qemu_plugin_id_t id, void *userdata);
void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id, tb_trans_cb cb);
void qemu_plugin_register_vcpu_tb_exec_inline(struct qemu_plugin_tb *tb, enum qemu_plugin_op op, void *ptr,
                                              uint64_t imm);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *tb);
uint64_t qemu_plugin_tb_vaddr(const struct qemu_plugin_tb *tb);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, udata_cb cb, void *userdata);

#define EXPORT __attribute__((visibility("default")))
EXPORT int qemu_plugin_version = 1;

static uint64_t executed;
static char out_path[4096], prof_path[4096];

/* per-block counters, open addressing on the start address; a full table
 * sends the rest to `unplaced` (reported) */
#define SLOTS (1u << 20)
static struct slot { uint64_t pc, insns; } slots[SLOTS];
static uint64_t unplaced;

static uint64_t *counter_of(uint64_t pc)
{
    uint32_t h = (uint32_t)((pc * 0x9e3779b97f4a7c15ull) >> 44) & (SLOTS - 1), i;
    for (i = 0; i < 64; i++, h = (h + 1) & (SLOTS - 1)) {
        if (slots[h].pc == pc + 1) return &slots[h].insns;
        if (slots[h].pc == 0) { slots[h].pc = pc + 1; return &slots[h].insns; }
    }
    return &unplaced;
}

static void on_translate(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    const uint64_t n = qemu_plugin_tb_n_insns(tb);
    (void)id;
    qemu_plugin_register_vcpu_tb_exec_inline(tb, QEMU_PLUGIN_INLINE_ADD_U64, &executed, n);
    if (prof_path[0])
        qemu_plugin_register_vcpu_tb_exec_inline(tb, QEMU_PLUGIN_INLINE_ADD_U64, counter_of(qemu_plugin_tb_vaddr(tb)), n);
}

static void on_exit(qemu_plugin_id_t id, void *unused)
{
    FILE *f = out_path[0] ? fopen(out_path, "w") : stderr;
    uint32_t i;
    (void)id;
    (void)unused;
    if (f) {
        fprintf(f, "instructions %llu\n", (unsigned long long)executed);
        if (f != stderr) fclose(f);
    }
    if (prof_path[0] && (f = fopen(prof_path, "w")) != NULL) {
        for (i = 0; i < SLOTS; i++)
            if (slots[i].pc && slots[i].insns)
                fprintf(f, "%llx %llu\n", (unsigned long long)(slots[i].pc - 1), (unsigned long long)slots[i].insns);
        if (unplaced) fprintf(f, "unplaced %llu\n", (unsigned long long)unplaced);
        fclose(f);
    }
}

static void take(const char *arg, const char *key, char *dst, size_t cap)
{
    const size_t k = strlen(key);
    if (strncmp(arg, key, k) == 0 && strlen(arg + k) < cap) strcpy(dst, arg + k);
}

EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc, char **argv)
{
    int i;
    (void)info;
    for (i = 0; i < argc; i++) {
        take(argv[i], "out=", out_path, sizeof out_path);
        take(argv[i], "prof=", prof_path, sizeof prof_path);
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
    qemu_plugin_register_atexit_cb(id, on_exit, NULL);
    return 0;
}
