/* Median by quickselect (in place, no allocation). */
#include "internal.h"

static dhpsf_s select_k(dhpsf_s *v, int n, int k)
{
    int lo = 0, hi = n - 1;
    while (lo < hi) {
        dhpsf_s pivot = v[(lo + hi) / 2];
        int i = lo, j = hi;
        while (i <= j) {
            while (v[i] < pivot) i++;
            while (v[j] > pivot) j--;
            if (i <= j) { dhpsf_s t = v[i]; v[i] = v[j]; v[j] = t; i++; j--; }
        }
        if (k <= j) hi = j; else if (k >= i) lo = i; else return v[k];
    }
    return v[k];
}

/* The two middle values of n > 0 values (equal when n is odd). Reorders v. */
void dhpsf_median_pair(dhpsf_s *v, int n, dhpsf_s *lo, dhpsf_s *hi)
{
    int i;
    *hi = select_k(v, n, n / 2);
    if (n & 1) { *lo = *hi; return; }
    *lo = v[0];
    for (i = 1; i < n / 2; i++) if (v[i] > *lo) *lo = v[i];
}

/* Median of n > 0 values (finite in the float build); even n gives the mean of the middle two.
 * Reorders v. */
dhpsf_s dhpsf_median(dhpsf_s *v, int n)
{
    dhpsf_s a = select_k(v, n, n / 2), b;
    int i;
    if (n & 1) return a;
    /* the lower middle is the largest value left of n/2 after selection */
    b = v[0];
    for (i = 1; i < n / 2; i++) if (v[i] > b) b = v[i];
#if DHPSF_FIXED
    return (dhpsf_s)(((int64_t)a + (int64_t)b) / 2);
#else
    return 0.5f * (a + b);
#endif
}
