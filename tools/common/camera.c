/* The camera file (camera.h). */
#include "camera.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "toolutil.h"

#define CAMERA_MAX_BYTES (64u << 10)

static int fail(char *err, size_t errlen, const char *path, int line, const char *what)
{
    if (line > 0) snprintf(err, errlen, "%s:%d: %s", path, line, what);
    else snprintf(err, errlen, "%s: %s", path, what);
    return -1;
}

int camera_load(const char *path, tool_camera *cam, char *err, size_t errlen)
{
    char *text, *line, *next;
    size_t len;
    int n = 0, seen_version = 0, rc = 0;
    memset(cam, 0, sizeof *cam);
    if (tool_read_file(path, CAMERA_MAX_BYTES, &text, &len, err, errlen) != 0) return -1;
    for (line = text; line && rc == 0; line = next) {
        char *tok[4], *save = NULL, *p;
        int k = 0;
        double v[2];
        next = strchr(line, '\n');
        if (next) *next++ = '\0';
        n++;
        if ((p = strchr(line, '#')) != NULL) *p = '\0';
        for (p = strtok_r(line, " \t\r", &save); p && k < 4; p = strtok_r(NULL, " \t\r", &save)) tok[k++] = p;
        if (k == 0) continue;
        if (!seen_version) {
            if (k != 2 || strcmp(tok[0], "dhpsf-camera") != 0 || strcmp(tok[1], "1") != 0)
                rc = fail(err, errlen, path, n, "not a camera file (first line must be 'dhpsf-camera 1')");
            seen_version = 1;
        } else if (strcmp(tok[0], "focal_mm") == 0) {
            if (k != 2 || tool_parse_float(tok[1], 1e-6, 1e5, &v[0]) != 0)
                rc = fail(err, errlen, path, n, "focal_mm: one number in (0, 1e5] mm");
            else cam->focal_mm = v[0];
        } else if (strcmp(tok[0], "pixel_um") == 0) {
            if (k != 2 || tool_parse_float(tok[1], 1e-6, 1e4, &v[0]) != 0)
                rc = fail(err, errlen, path, n, "pixel_um: one number in (0, 1e4] um");
            else cam->pixel_um = v[0];
        } else if (strcmp(tok[0], "principal_px") == 0) {
            if (k != 3 || tool_parse_float(tok[1], -1e6, 1e6, &v[0]) != 0 ||
                tool_parse_float(tok[2], -1e6, 1e6, &v[1]) != 0)
                rc = fail(err, errlen, path, n, "principal_px: two numbers (x y, pixels)");
            else {
                cam->cx = v[0];
                cam->cy = v[1];
                cam->has_principal = 1;
            }
        } else {
            char what[96];
            snprintf(what, sizeof what, "unknown key '%.40s'", tok[0]);
            rc = fail(err, errlen, path, n, what);
        }
    }
    free(text);
    if (rc == 0 && !seen_version) rc = fail(err, errlen, path, 0, "empty camera file");
    if (rc == 0 && (cam->focal_mm <= 0.0 || cam->pixel_um <= 0.0))
        rc = fail(err, errlen, path, 0, "focal_mm and pixel_um are required");
    return rc;
}

void camera_principal(const tool_camera *cam, int width, int height, double *cx, double *cy)
{
    *cx = cam->has_principal ? cam->cx : 0.5 * (width - 1);
    *cy = cam->has_principal ? cam->cy : 0.5 * (height - 1);
}
