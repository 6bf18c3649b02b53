/*
 * The golden test vector file format (docs/golden.md), shared by the
 * generator (tools/golden/dhpsf-golden.c), the golden test (tests/unit/test_golden.c) and
 * the OpenCV cross-check (tests/unit/test_opencv.cpp). Header-only, C99 and C++.
 *
 *   file    := "DHPSGOLD" u32 version(=1) u32 nsections section*
 *   section := char name[24] (NUL-padded) u32 type u32 count
 *              data[count] (little-endian) zero-padding to a multiple of 4
 *
 * type: 1 u8, 2 u16, 3 i32, 4 f32 (IEEE-754 bits), 5 text (count bytes, no NUL).
 * Every integer in the file is little-endian whatever the host.
 */
#ifndef DHPSF_GOLDEN_FMT_H
#define DHPSF_GOLDEN_FMT_H
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define GF_MAGIC "DHPSGOLD"
#define GF_VERSION 1u
#define GF_NAME_LEN 24
#define GF_MAX_SECTIONS 64

enum { GF_U8 = 1, GF_U16 = 2, GF_I32 = 3, GF_F32 = 4, GF_TEXT = 5 };

static inline size_t gf_type_size(uint32_t type)
{
    return type == GF_U16 ? 2u : (type == GF_I32 || type == GF_F32) ? 4u : 1u;
}

/* ------------------------------------------------------------------ write */

typedef struct {
    const char *name;
    uint32_t type;
    uint32_t count;
    const void *data;   /* host representation: uint8_t, uint16_t, int32_t, float, char */
} gf_out;

static inline void gf_put_u32(FILE *f, uint32_t v)
{
    unsigned char b[4];
    b[0] = (unsigned char)v; b[1] = (unsigned char)(v >> 8);
    b[2] = (unsigned char)(v >> 16); b[3] = (unsigned char)(v >> 24);
    fwrite(b, 1, 4, f);
}

/* 0 on success, -1 on an I/O error. */
static inline int gf_write(const char *path, const gf_out *s, int n)
{
    FILE *f = fopen(path, "wb");
    int i;
    uint32_t k;
    if (!f) return -1;
    fwrite(GF_MAGIC, 1, 8, f);
    gf_put_u32(f, GF_VERSION);
    gf_put_u32(f, (uint32_t)n);
    for (i = 0; i < n; i++) {
        char name[GF_NAME_LEN];
        size_t bytes = gf_type_size(s[i].type) * s[i].count;
        memset(name, 0, sizeof name);
        strncpy(name, s[i].name, GF_NAME_LEN - 1);
        fwrite(name, 1, GF_NAME_LEN, f);
        gf_put_u32(f, s[i].type);
        gf_put_u32(f, s[i].count);
        for (k = 0; k < s[i].count; k++) {
            if (s[i].type == GF_U16) {
                uint16_t v = ((const uint16_t *)s[i].data)[k];
                unsigned char b[2];
                b[0] = (unsigned char)v; b[1] = (unsigned char)(v >> 8);
                fwrite(b, 1, 2, f);
            } else if (s[i].type == GF_I32 || s[i].type == GF_F32) {
                uint32_t v;
                memcpy(&v, (const char *)s[i].data + 4u * k, 4);
                gf_put_u32(f, v);
            } else {
                fwrite((const char *)s[i].data + k, 1, 1, f);
            }
        }
        while (bytes % 4) { fputc(0, f); bytes++; }
    }
    if (fclose(f) != 0) return -1;
    return 0;
}

/* ------------------------------------------------------------------- read */

typedef struct {
    char name[GF_NAME_LEN + 1];
    uint32_t type, count;
    const unsigned char *data;   /* little-endian bytes inside gf_file.buf */
} gf_section;

typedef struct {
    unsigned char *buf;
    size_t len;
    int n;
    gf_section sec[GF_MAX_SECTIONS];
} gf_file;

static inline uint32_t gf_le32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

/* Reads and indexes a whole file. 0 ok; -1 missing/unreadable; -2 malformed
 * (bad magic, version, truncated, too many sections). */
static inline int gf_load(const char *path, gf_file *g)
{
    FILE *f = fopen(path, "rb");
    long sz = -1;
    size_t pos;
    uint32_t i, n;
    memset(g, 0, sizeof *g);
    if (!f) return -1;
    if (fseek(f, 0, SEEK_END) != 0 || (sz = ftell(f)) < 16 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        return sz >= 0 && sz < 16 ? -2 : -1;
    }
    g->buf = (unsigned char *)malloc((size_t)sz);
    if (!g->buf || fread(g->buf, 1, (size_t)sz, f) != (size_t)sz) {
        fclose(f); free(g->buf); g->buf = NULL;
        return -1;
    }
    fclose(f);
    g->len = (size_t)sz;
    if (memcmp(g->buf, GF_MAGIC, 8) != 0 || gf_le32(g->buf + 8) != GF_VERSION) return -2;
    n = gf_le32(g->buf + 12);
    if (n > GF_MAX_SECTIONS) return -2;
    pos = 16;
    for (i = 0; i < n; i++) {
        gf_section *s = &g->sec[i];
        size_t bytes;
        if (g->len - pos < GF_NAME_LEN + 8) return -2;
        memcpy(s->name, g->buf + pos, GF_NAME_LEN);
        s->name[GF_NAME_LEN] = '\0';
        s->type = gf_le32(g->buf + pos + GF_NAME_LEN);
        s->count = gf_le32(g->buf + pos + GF_NAME_LEN + 4);
        if (s->type < GF_U8 || s->type > GF_TEXT) return -2;
        pos += GF_NAME_LEN + 8;
        bytes = gf_type_size(s->type) * (size_t)s->count;
        if (bytes > g->len - pos) return -2;
        s->data = g->buf + pos;
        pos += (bytes + 3u) & ~(size_t)3u;
        if (pos > g->len) pos = g->len;
    }
    g->n = (int)n;
    return 0;
}

static inline void gf_free(gf_file *g)
{
    free(g->buf);
    memset(g, 0, sizeof *g);
}

static inline const gf_section *gf_find(const gf_file *g, const char *name, uint32_t type)
{
    int i;
    for (i = 0; i < g->n; i++)
        if (strcmp(g->sec[i].name, name) == 0 && g->sec[i].type == type) return &g->sec[i];
    return NULL;
}

/* Copies section `name` of `type` into out (host representation), exactly
 * `count` elements; -1 when the section is missing or of another length. */
static inline int gf_get(const gf_file *g, const char *name, uint32_t type, void *out, size_t count)
{
    const gf_section *s = gf_find(g, name, type);
    size_t k;
    if (!s || s->count != count) return -1;
    for (k = 0; k < count; k++) {
        const unsigned char *p = s->data + gf_type_size(type) * k;
        if (type == GF_U16) ((uint16_t *)out)[k] = (uint16_t)(p[0] | p[1] << 8);
        else if (type == GF_I32 || type == GF_F32) {
            uint32_t v = gf_le32(p);
            memcpy((char *)out + 4u * k, &v, 4);
        } else ((unsigned char *)out)[k] = p[0];
    }
    return 0;
}

/* Element count of a section, or -1. */
static inline long gf_count(const gf_file *g, const char *name, uint32_t type)
{
    const gf_section *s = gf_find(g, name, type);
    return s ? (long)s->count : -1;
}

/* A text section as a malloc'd NUL-terminated string (NULL if missing). */
static inline char *gf_text(const gf_file *g, const char *name)
{
    const gf_section *s = gf_find(g, name, GF_TEXT);
    char *t;
    if (!s) return NULL;
    t = (char *)malloc((size_t)s->count + 1);
    if (!t) return NULL;
    memcpy(t, s->data, s->count);
    t[s->count] = '\0';
    return t;
}

/* 64-bit FNV-1a over bytes: the fixed vectors name the float vectors' input
 * by this digest instead of repeating it. */
static inline uint64_t gf_fnv1a(const void *data, size_t len, uint64_t h)
{
    const unsigned char *p = (const unsigned char *)data;
    size_t i;
    for (i = 0; i < len; i++) { h ^= p[i]; h *= 0x100000001b3ull; }
    return h;
}
#define GF_FNV_INIT 0xcbf29ce484222325ull

/* Digest of host data as it is serialised in a section (little-endian). */
static inline uint64_t gf_digest(uint32_t type, const void *data, size_t count)
{
    uint64_t h = GF_FNV_INIT;
    size_t k, sz = gf_type_size(type);
    for (k = 0; k < count; k++) {
        unsigned char b[4];
        uint32_t v = 0;
        if (sz == 1) v = ((const unsigned char *)data)[k];
        else if (sz == 2) v = ((const uint16_t *)data)[k];
        else memcpy(&v, (const char *)data + 4u * k, 4);
        b[0] = (unsigned char)v; b[1] = (unsigned char)(v >> 8);
        b[2] = (unsigned char)(v >> 16); b[3] = (unsigned char)(v >> 24);
        h = gf_fnv1a(b, sz, h);
    }
    return h;
}

/* Digest of a section's stored bytes (equals gf_digest of its host data). */
static inline uint64_t gf_section_digest(const gf_section *s)
{
    return gf_fnv1a(s->data, gf_type_size(s->type) * (size_t)s->count, GF_FNV_INIT);
}
#endif
