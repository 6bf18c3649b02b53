/* The scene's object: textures (dead leaves, noise, text, periodic, a file) and flat regions. */
#include "sim.h"

/* 5x7 glyphs, bit 4 = leftmost column: A-Z then 0-9. */
static const uint8_t font5x7[36][7] = {
    {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}, {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E},
    {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E}, {0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E},
    {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F}, {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10},
    {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F}, {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11},
    {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E}, {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C},
    {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11}, {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F},
    {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11}, {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11},
    {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}, {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10},
    {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D}, {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11},
    {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E}, {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04},
    {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}, {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04},
    {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A}, {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11},
    {0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04}, {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F},
    {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}, {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E},
    {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}, {0x1E, 0x01, 0x01, 0x0E, 0x01, 0x01, 0x1E},
    {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}, {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E},
    {0x0E, 0x10, 0x10, 0x1E, 0x11, 0x11, 0x0E}, {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08},
    {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}, {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x01, 0x0E},
};

/* Dead leaves: opaque discs of random colour painted back to front (later
 * discs occlude earlier ones), radii with density ∝ r^-3 (scale invariant),
 * until the discs' total area is several times the image's. Values [0, 1];
 * with three planes each disc's colour is its grey mixed half-and-half with
 * a random colour, so the planes correlate as natural images do. */
void texture_leaves(float **o, int nch, int w, int h, rng_t *r)
{
    double rmin = 1.5, rmax = (w < h ? w : h) / 6.0;
    if (rmax < 4.0)
        rmax = 4.0;
    double a2 = 1.0 / (rmin * rmin), b2 = 1.0 / (rmax * rmax);
    size_t n = (size_t)w * h;
    double bg = rng_uniform(r);
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++)
            o[c][i] = (float)bg;
    double covered = 0.0, target = 8.0 * (w + 2.0 * rmax) * (h + 2.0 * rmax);
    while (covered < target) {
        double rad = 1.0 / sqrt(a2 - rng_uniform(r) * (a2 - b2));
        double cx = -rad + rng_uniform(r) * (w + 2.0 * rad);
        double cy = -rad + rng_uniform(r) * (h + 2.0 * rad);
        float g[3];
        g[0] = (float)rng_uniform(r);
        if (nch == 3) {
            double grey = g[0];
            for (int c = 0; c < 3; c++)
                g[c] = (float)(0.5 * grey + 0.5 * rng_uniform(r));
        }
        covered += PI * rad * rad;
        int y0 = (int)ceil(cy - rad), y1 = (int)floor(cy + rad);
        if (y0 < 0)
            y0 = 0;
        if (y1 > h - 1)
            y1 = h - 1;
        for (int y = y0; y <= y1; y++) {
            double dy = y - cy, hw2 = rad * rad - dy * dy;
            if (hw2 < 0.0)
                continue;
            double hw = sqrt(hw2);
            int x0 = (int)ceil(cx - hw), x1 = (int)floor(cx + hw);
            if (x0 < 0)
                x0 = 0;
            if (x1 > w - 1)
                x1 = w - 1;
            for (int c = 0; c < nch; c++)
                for (int x = x0; x <= x1; x++)
                    o[c][(size_t)y * w + x] = g[c];
        }
    }
}

/* Smooth value noise on a lattice of spacing s: hashed lattice values, bilinear
 * with a smoothstep weight. */
static double lattice(uint64_t seed, int oct, long ix, long iy)
{
    uint64_t k = mix64(seed ^ mix64(((uint64_t)(uint32_t)ix << 32 | (uint32_t)iy) + (uint64_t)oct * 0x51ED27ULL));
    return (double)(k >> 11) * (1.0 / 9007199254740992.0);
}

/* Octaves of value noise at spacings 2..128 px with amplitude ∝ spacing^hurst
 * (small hurst: more fine detail); each octave's lattice is shifted by a
 * random offset so that lattice lines of different octaves do not align. */
static void texture_noise(float *o, int w, int h, uint64_t seed, double hurst)
{
    size_t n = (size_t)w * h;
    for (size_t i = 0; i < n; i++)
        o[i] = 0.0f;
    for (int oct = 1; oct <= 7; oct++) {
        double s = (double)(1 << oct), amp = pow(s, hurst);
        double offx = lattice(seed, oct + 100, 0, 0) * s, offy = lattice(seed, oct + 200, 0, 0) * s;
        for (int y = 0; y < h; y++) {
            double fy = (y + offy) / s;
            long iy = (long)floor(fy);
            double ty = fy - iy;
            ty = ty * ty * (3.0 - 2.0 * ty);
            for (int x = 0; x < w; x++) {
                double fx = (x + offx) / s;
                long ix = (long)floor(fx);
                double tx = fx - ix;
                tx = tx * tx * (3.0 - 2.0 * tx);
                double v00 = lattice(seed, oct, ix, iy), v10 = lattice(seed, oct, ix + 1, iy);
                double v01 = lattice(seed, oct, ix, iy + 1), v11 = lattice(seed, oct, ix + 1, iy + 1);
                double v = (v00 + (v10 - v00) * tx) * (1.0 - ty) + (v01 + (v11 - v01) * tx) * ty;
                o[(size_t)y * w + x] += (float)(amp * v);
            }
        }
    }
    float lo = o[0], hi = o[0];
    for (size_t i = 0; i < n; i++) {
        lo = o[i] < lo ? o[i] : lo;
        hi = o[i] > hi ? o[i] : hi;
    }
    float span = hi > lo ? hi - lo : 1.0f;
    for (size_t i = 0; i < n; i++)
        o[i] = (o[i] - lo) / span;
}

/* Colour noise: a shared field plus one per plane (60/40), each plane
 * stretched to [0, 1]. */
void texture_noise_planes(float **o, int nch, int w, int h, uint64_t seed, double hurst)
{
    texture_noise(o[0], w, h, seed, hurst);
    if (nch == 1)
        return;
    size_t n = (size_t)w * h;
    float *own = xmalloc(sizeof(float) * n);
    for (int c = nch - 1; c >= 0; c--) {
        texture_noise(own, w, h, mix64(seed + 0x5EED0000ULL + (uint64_t)c), hurst);
        float lo = INFINITY, hi = -INFINITY;
        for (size_t i = 0; i < n; i++) {
            float v = 0.6f * o[0][i] + 0.4f * own[i];
            o[c][i] = v; /* o[0] is read before it is overwritten: c = 0 comes last */
            lo = v < lo ? v : lo;
            hi = v > hi ? v : hi;
        }
        float span = hi > lo ? hi - lo : 1.0f;
        for (size_t i = 0; i < n; i++)
            o[c][i] = (o[c][i] - lo) / span;
    }
    free(own);
}

/* Lines of random words in the built-in font at random scales, each line
 * its own light background and dark ink. */
void texture_text(float **o, int nch, int w, int h, rng_t *r)
{
    int y = 0;
    while (y < h) {
        int scale = 1 + (int)(rng_uniform(r) * 4.0); /* 1..4 px per font pixel */
        int lh = 9 * scale;
        float bg[3], ink[3];
        bg[0] = (float)(0.6 + 0.4 * rng_uniform(r));
        ink[0] = (float)(0.3 * rng_uniform(r));
        for (int c = 1; c < nch; c++) { /* tinted paper and ink */
            bg[c] = (float)(bg[0] * (0.8 + 0.2 * rng_uniform(r)));
            ink[c] = (float)(ink[0] + 0.2 * rng_uniform(r));
        }
        for (int c = 0; c < nch; c++)
            for (int yy = y; yy < y + lh && yy < h; yy++)
                for (int x = 0; x < w; x++)
                    o[c][(size_t)yy * w + x] = bg[c];
        int x = -(int)(rng_uniform(r) * 6.0 * scale);
        int word = 0, wlen = 2 + (int)(rng_uniform(r) * 8.0);
        while (x < w) {
            if (word == wlen) { /* a space, then a new word */
                x += 6 * scale;
                word = 0;
                wlen = 2 + (int)(rng_uniform(r) * 8.0);
                continue;
            }
            int g = (int)(rng_uniform(r) * 36.0);
            for (int row = 0; row < 7; row++)
                for (int col = 0; col < 5; col++) {
                    if (!(font5x7[g][row] >> (4 - col) & 1))
                        continue;
                    for (int sy = 0; sy < scale; sy++)
                        for (int sx = 0; sx < scale; sx++) {
                            int px = x + col * scale + sx, py = y + scale + row * scale + sy;
                            if (px >= 0 && px < w && py < h)
                                for (int c = 0; c < nch; c++)
                                    o[c][(size_t)py * w + px] = ink[c];
                        }
                }
            x += 6 * scale;
            word++;
        }
        y += lh;
    }
}

/* A woven-looking periodic pattern: the product of two smoothed square
 * waves of period `period` px along axes turned by `angle` degrees, so the
 * image repeats on a square lattice (and has the harmonics real fabrics,
 * tiles and bricks have). 5% dead-leaves keeps the spectrum from being a
 * pure comb. Colour: per-plane gain and offset. */
void texture_periodic(float **o, int nch, int w, int h, double period, double angle, rng_t *r)
{
    double ca = cos(angle * PI / 180.0), sa = sin(angle * PI / 180.0), k = 2.0 * PI / period;
    float *leaf[1];
    size_t n = (size_t)w * h;
    leaf[0] = xmalloc(sizeof(float) * n);
    texture_leaves(leaf, 1, w, h, r);
    double gain[3] = {1, 1, 1}, off[3] = {0, 0, 0};
    for (int c = 0; c < nch && nch == 3; c++) {
        gain[c] = 0.7 + 0.3 * rng_uniform(r);
        off[c] = 0.15 * rng_uniform(r);
    }
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double u = x * ca + y * sa, v = -x * sa + y * ca;
            double a = tanh(3.0 * cos(k * u)), b = tanh(3.0 * cos(k * v));
            double g = 0.5 + 0.45 * a * b;
            size_t i = (size_t)y * w + x;
            g = 0.95 * g + 0.05 * leaf[0][i];
            for (int c = 0; c < nch; c++)
                o[c][i] = (float)(off[c] + gain[c] * g * (1.0 - off[c]));
        }
    free(leaf[0]);
}

/* Flat, untextured regions: `count` rectangles (sides size .. size + 0.15
 * of the short side) painted with one colour each over the texture; mask gets 1 there. */
void flat_regions(float **o, int nch, int w, int h, long count, double size, rng_t *r, unsigned char *mask)
{
    int s = w < h ? w : h;
    memset(mask, 0, (size_t)w * h);
    for (long k = 0; k < count; k++) {
        int rw = (int)(s * (size + 0.15 * rng_uniform(r))), rh = (int)(s * (size + 0.15 * rng_uniform(r)));
        rw = rw > w ? w : rw;
        rh = rh > h ? h : rh;
        int x0 = (int)((w - rw) * rng_uniform(r)), y0 = (int)((h - rh) * rng_uniform(r));
        float v[3];
        v[0] = (float)(0.2 + 0.6 * rng_uniform(r));
        for (int c = 1; c < nch; c++)
            v[c] = (float)(v[0] * (0.8 + 0.4 * rng_uniform(r)));
        for (int y = y0; y < y0 + rh; y++)
            for (int x = x0; x < x0 + rw; x++) {
                for (int c = 0; c < nch; c++)
                    o[c][(size_t)y * w + x] = v[c] > 1.0f ? 1.0f : v[c];
                mask[(size_t)y * w + x] = 1;
            }
    }
}

/* A texture file: PGM or PPM scaled to [0, 1]; grey from colour by Rec. 601
 * luma, colour from grey by copying. */
void texture_file(const char *path, float **o, int nch, int w, int h)
{
    img_t img;
    read_pnm(path, &img);
    if (img.width != w || img.height != h)
        die("%s is %dx%d but the scene is %dx%d", path, img.width, img.height, w, h);
    size_t n = (size_t)w * h;
    for (size_t i = 0; i < n; i++) {
        double v[3];
        for (int c = 0; c < img.channels; c++) {
            size_t k = i * (size_t)img.channels + (size_t)c;
            v[c] = (img.bytes == 1 ? ((const uint8_t *)img.data)[k] : ((const uint16_t *)img.data)[k]) /
                   (double)img.maxval;
        }
        if (nch == 1)
            o[0][i] = (float)(img.channels == 3 ? 0.299 * v[0] + 0.587 * v[1] + 0.114 * v[2] : v[0]);
        else
            for (int c = 0; c < 3; c++)
                o[c][i] = (float)(img.channels == 3 ? v[c] : v[0]);
    }
    img_free(&img);
}
