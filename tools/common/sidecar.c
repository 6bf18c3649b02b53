/* The JSON sidecar (sidecar.h). */
#include "sidecar.h"

#include <stdio.h>
#include <stdlib.h>

#include "dhpsf/calib_blob.h"
#include "outfile.h"

int calib_identity(const dhpsf_calib *cal, uint32_t *crc)
{
    size_t n = dhpsf_calib_blob_size(cal), written = 0;
    unsigned char *blob;
    int rc = -1;
    if (n < 4 || (blob = malloc(n)) == NULL) return -1;
    if (dhpsf_calib_blob_write(cal, blob, n, &written) == DHPSF_OK && written == n) {
        /* the blob ends with the little-endian CRC-32 of every byte before it */
        *crc = (uint32_t)blob[n - 4] | (uint32_t)blob[n - 3] << 8 | (uint32_t)blob[n - 2] << 16 |
               (uint32_t)blob[n - 1] << 24;
        rc = 0;
    }
    free(blob);
    return rc;
}

/* s as a JSON string (quotes included), or null */
static void json_str(FILE *f, const char *s)
{
    if (!s) {
        fputs("null", f);
        return;
    }
    fputc('"', f);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\') fprintf(f, "\\%c", c);
        else if (c < 0x20) fprintf(f, "\\u%04x", c);
        else fputc(c, f);
    }
    fputc('"', f);
}

int sidecar_write(const char *path, const sidecar_info *s, char *err, size_t errlen)
{
    outfile o;
    FILE *f;
    uint32_t crc = 0;
    int have_crc = s->cal && calib_identity(s->cal, &crc) == 0;
    if (outfile_open(&o, path, OUTFILE_NOSYNC, err, errlen) != 0) return -1;
    f = o.f;
    fputs("{\n  \"dhpsf_sidecar\": 1,\n  \"tool\": ", f);
    json_str(f, s->tool);
    fputs(",\n  \"format\": ", f);
    json_str(f, s->format);
    fputs(",\n  \"data\": ", f);
    json_str(f, s->data);
    fprintf(f, ",\n  \"width\": %d,\n  \"height\": %d,\n", s->width, s->height);
    fprintf(f, "  \"sample\": \"uint16\",\n  \"byte_order\": \"little\",\n");
    fprintf(f, "  \"depth_scale_mm\": %.9g,\n  \"depth_units\": \"mm\",\n  \"invalid\": 0,\n", s->depth_scale_mm);
    fputs("  \"saturated\": 65535,\n  \"device\": ", f);
    json_str(f, s->device);
    fputs(",\n  \"pixel_format\": ", f);
    json_str(f, s->pixel_format);
    fputs(",\n  \"timestamps\": {\"file\": ", f);
    json_str(f, s->frames_file);
    fputs(", \"clock\": ", f);
    json_str(f, s->clock);
    fputs(", \"columns\": \"frame,sequence,timestamp_ns\"},\n", f);
    if (s->camera) {
        double cx, cy;
        camera_principal(s->camera, s->width, s->height, &cx, &cy);
        fprintf(f,
                "  \"intrinsics\": {\"focal_mm\": %.9g, \"pixel_um\": %.9g, \"principal_px\": [%.9g, %.9g], "
                "\"fx_px\": %.9g, \"fy_px\": %.9g},\n",
                s->camera->focal_mm, s->camera->pixel_um, cx, cy, s->camera->focal_mm * 1e3 / s->camera->pixel_um,
                s->camera->focal_mm * 1e3 / s->camera->pixel_um);
    } else {
        fputs("  \"intrinsics\": null,\n", f);
    }
    fputs("  \"calibration\": {\"file\": ", f);
    json_str(f, s->calib_path);
    if (have_crc) fprintf(f, ", \"crc32\": \"%08lx\"", (unsigned long)crc);
    else fputs(", \"crc32\": null", f);
    if (s->cal)
        fprintf(f, ", \"samples\": %d, \"z_range_mm\": [%.9g, %.9g]", s->cal->n, (double)s->cal->z_mm[0],
                (double)s->cal->z_mm[s->cal->n - 1]);
    fputs("},\n", f);
    if (s->cfg)
        fprintf(f,
                "  \"processing\": {\"arithmetic\": \"%s\", \"tile\": [%d, %d], \"q\": %d, \"conf_min\": %.9g, "
                "\"median\": %d},\n",
                dhpsf_arithmetic(), s->cfg->tile_w, s->cfg->tile_h, s->cfg->q, (double)s->cfg->conf_min,
                s->cfg->median);
    if (s->frames < 0) fputs("  \"frames\": null\n}\n", f);
    else fprintf(f, "  \"frames\": %ld\n}\n", s->frames);
    return outfile_commit(&o, err, errlen);
}
