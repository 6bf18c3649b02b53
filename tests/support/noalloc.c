/* LD_PRELOAD library: a libc allocator that aborts once armed.
 *
 *   LD_PRELOAD=build/tests/noalloc.so ./build/tests/test_noalloc
 *
 * Until armed, malloc/calloc/realloc/free/posix_memalign/aligned_alloc/
 * memalign/valloc/pvalloc forward to the next definition (libc). The test
 * arms it only around the calls that must not allocate, through
 *
 *   void noalloc_arm(int mode);   0 = off, 1 = abort on any call, 2 = count only
 *   long noalloc_count(void);     calls seen while armed (mode 2)
 *
 * which it finds with dlsym(RTLD_DEFAULT, "noalloc_arm"); their absence
 * tells the test the library is not preloaded. NOALLOC_ARM=1 in the
 * environment arms it from the start (for whole programs that must never
 * allocate; rarely useful, since the C runtime itself allocates).
 *
 * The real functions are found with dlsym(RTLD_NEXT); dlsym may itself call
 * calloc, which is served from a small static arena while resolving. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void *(*real_malloc)(size_t);
static void *(*real_calloc)(size_t, size_t);
static void *(*real_realloc)(void *, size_t);
static void (*real_free)(void *);
static int (*real_posix_memalign)(void **, size_t, size_t);
static void *(*real_aligned_alloc)(size_t, size_t);
static void *(*real_memalign)(size_t, size_t);

static volatile int armed;
static volatile long seen;
static int resolving;

static _Alignas(16) unsigned char arena[8192];
static size_t arena_used;

static int in_arena(const void *p)
{
    return (const unsigned char *)p >= arena && (const unsigned char *)p < arena + sizeof arena;
}

static void *arena_alloc(size_t n)
{
    void *p;
    n = (n + 15u) & ~(size_t)15u;
    if (arena_used + n > sizeof arena) return NULL;
    p = arena + arena_used;
    arena_used += n;
    memset(p, 0, n);
    return p;
}

static void say(const char *s)
{
    ssize_t r = write(2, s, strlen(s));
    (void)r;
}

static void resolve(void)
{
    if (real_malloc || resolving) return;
    resolving = 1;
    real_calloc = (void *(*)(size_t, size_t))dlsym(RTLD_NEXT, "calloc");
    real_malloc = (void *(*)(size_t))dlsym(RTLD_NEXT, "malloc");
    real_realloc = (void *(*)(void *, size_t))dlsym(RTLD_NEXT, "realloc");
    real_free = (void (*)(void *))dlsym(RTLD_NEXT, "free");
    real_posix_memalign = (int (*)(void **, size_t, size_t))dlsym(RTLD_NEXT, "posix_memalign");
    real_aligned_alloc = (void *(*)(size_t, size_t))dlsym(RTLD_NEXT, "aligned_alloc");
    real_memalign = (void *(*)(size_t, size_t))dlsym(RTLD_NEXT, "memalign");
    resolving = 0;
}

/* Called on every entry: abort (mode 1) or count (mode 2) when armed. */
static void check(const char *what)
{
    if (!armed) return;
    seen++;
    if (armed == 1) {
        armed = 0; /* abort() and the message must not recurse */
        say("noalloc: ");
        say(what);
        say(" called while armed\n");
        abort();
    }
}

__attribute__((visibility("default"))) void noalloc_arm(int mode)
{
    if (mode) seen = 0;
    armed = mode;
}
__attribute__((visibility("default"))) long noalloc_count(void) { return seen; }

__attribute__((constructor)) static void noalloc_init(void)
{
    const char *e;
    resolve();
    e = getenv("NOALLOC_ARM");
    if (e && e[0] == '1') armed = 1;
}

void *malloc(size_t n)
{
    check("malloc");
    resolve();
    if (!real_malloc) return arena_alloc(n);
    return real_malloc(n);
}

void *calloc(size_t n, size_t s)
{
    check("calloc");
    if (!real_calloc) {
        resolve();
        if (!real_calloc) {
            if (s && n > (size_t)-1 / s) return NULL;
            return arena_alloc(n * s);
        }
    }
    return real_calloc(n, s);
}

void *realloc(void *p, size_t n)
{
    check("realloc");
    resolve();
    if (in_arena(p)) {
        size_t left = (size_t)(arena + sizeof arena - (unsigned char *)p);
        void *q = malloc(n);
        if (q) memcpy(q, p, n < left ? n : left);
        return q;
    }
    return real_realloc(p, n);
}

void free(void *p)
{
    check("free");
    if (!p || in_arena(p)) return;
    resolve();
    if (real_free) real_free(p);
}

int posix_memalign(void **out, size_t al, size_t n)
{
    check("posix_memalign");
    resolve();
    return real_posix_memalign(out, al, n);
}

void *aligned_alloc(size_t al, size_t n)
{
    check("aligned_alloc");
    resolve();
    return real_aligned_alloc(al, n);
}

void *memalign(size_t al, size_t n)
{
    check("memalign");
    resolve();
    return real_memalign(al, n);
}
