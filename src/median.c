/* Median by quickselect (in place, no allocation). */
#include "internal.h"

static float select_k(float *v, int n, int k)
{
    int lo = 0, hi = n - 1;
    while (lo < hi) {
        float pivot = v[(lo + hi) / 2];
        int i = lo, j = hi;
        while (i <= j) {
            while (v[i] < pivot) i++;
            while (v[j] > pivot) j--;
            if (i <= j) { float t = v[i]; v[i] = v[j]; v[j] = t; i++; j--; }
        }
        if (k <= j) hi = j; else if (k >= i) lo = i; else return v[k];
    }
    return v[k];
}

/* Median of n > 0 finite values; even n gives the mean of the middle two.
 * Reorders v. */
float dhpsf_median_f32(float *v, int n)
{
    float a = select_k(v, n, n / 2), b;
    int i;
    if (n & 1) return a;
    /* the lower middle is the largest value left of n/2 after selection */
    b = v[0];
    for (i = 1; i < n / 2; i++) if (v[i] > b) b = v[i];
    return 0.5f * (a + b);
}
