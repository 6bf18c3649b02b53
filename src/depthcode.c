/* Depth to 16-bit codes: one rule for every 16-bit depth output. */
#include "dhpsf/dhpsf.h"

dhpsf_err dhpsf_depth_to_u16(const float *z_mm, size_t n, float codes_per_mm, uint16_t *out)
{
    size_t i;
    if ((n > 0 && (!z_mm || !out)) || !(codes_per_mm > 0.0f && codes_per_mm <= 3.4e38f)) return DHPSF_ERR_ARG;
    for (i = 0; i < n; i++) {
        const float z = z_mm[i];
        double v;
        /* NaN and both infinities fail one of these; no libm needed */
        if (!(z > 0.0f) || !(z <= 3.4e38f)) {
            out[i] = 0;
            continue;
        }
        /* double, so that z·10 rounds exactly as the tools always did */
        v = (double)z * (double)codes_per_mm + 0.5;
        if (v < 1.0) out[i] = 1;
        else out[i] = v >= 65535.0 ? 65535 : (uint16_t)v;
    }
    return DHPSF_OK;
}
