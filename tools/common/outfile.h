/* Output files that are complete or absent.
 *
 * A regular file (or a name that does not exist yet) is written to a
 * temporary name in the same directory (".NAME.XXXXXX") and renamed over the
 * target only after every byte was flushed, synced and closed: a failed or
 * interrupted write leaves the target as it was and no new file.
 *
 * Anything that is not a regular file is never removed, renamed over or
 * truncated behind the user's back:
 *   - a symlink is followed: the file it points to is replaced (the link
 *     stays); a link to nothing is refused;
 *   - a character device, a FIFO or a socket (/dev/null, /dev/stdout, a
 *     pipe) is written in place, and an error says so;
 *   - "-" is standard output, written in place;
 *   - a directory is refused.
 * Every error message is one line "PATH: reason" with the errno text. */
#ifndef DHPSF_TOOLS_OUTFILE_H
#define DHPSF_TOOLS_OUTFILE_H
#include <stddef.h>
#include <stdio.h>

#define OUTFILE_PATH_MAX 4096

typedef struct {
    FILE *f;                     /* write here (fwrite, fprintf, libpng, ...) */
    char path[OUTFILE_PATH_MAX]; /* the name the user gave */
    char dest[OUTFILE_PATH_MAX]; /* the file renamed over (the symlink's target) */
    char tmp[OUTFILE_PATH_MAX];  /* the temporary, "" when writing in place */
    const char *kind;            /* in place: "standard output", "a character device", ... */
    int sync;                    /* fsync before the rename */
    int fd;                      /* under f */
    int err;                     /* the first write error (errno), 0 while none */
} outfile;

/* flags for outfile_open */
#define OUTFILE_NOSYNC 1 /* skip the fsync (many small files, e.g. per streamed frame) */

/* Flags added to every later outfile_open (e.g. OUTFILE_NOSYNC for a tool
 * writing a file per streamed frame through helpers that take no flags). */
void outfile_set_default_flags(int flags);

/* Opens path for writing (binary). 0, or -1 with "PATH: reason" in err and
 * nothing created. *o must stay where it is until the commit or abort (the
 * stream refers to it). */
int outfile_open(outfile *o, const char *path, int flags, char *err, size_t errlen);

/* Flushes, syncs, closes and renames over the target. 0, or -1 with
 * "PATH: reason" in err: the temporary is removed, the target untouched (a
 * non-regular target was written in place and stays; the message says so).
 * o->f is closed either way. */
int outfile_commit(outfile *o, char *err, size_t errlen);

/* Gives up: closes and removes the temporary; the target is untouched. */
void outfile_abort(outfile *o);

/* The whole of data[0..len) to path through outfile_open/commit. */
int outfile_write_all(const char *path, const void *data, size_t len, int flags, char *err, size_t errlen);
#endif
