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
 *   - "-" is standard output, written in place; refused when fd 1 was
 *     closed when the program started (fds 0, 1 and 2 get /dev/null then,
 *     before main, so no file a tool opens can take their place);
 *   - a symlink no path resolves that names a pipe or a socket
 *     (/dev/stdout, /proc/self/fd/1 into a pipe) is written in place;
 *   - a directory is refused.
 * Only a regular file is synced (a pipe, a terminal, /dev/null cannot be).
 * While a temporary exists, a fatal signal left at its default (HUP, INT,
 * QUIT, TERM, USR1, USR2, ALRM, PIPE, VTALRM, PROF, XCPU, ...) removes every
 * temporary, then ends the program as the signal would; SIGXFSZ is ignored,
 * so a write beyond ulimit -f fails with EFBIG like any write error.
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

/* For a tool's own signal handler (async-signal-safe): removes every
 * temporary, restores sig's default action and raises it again. */
void outfile_fatal_signal(int sig);

/* 1 if path is "-" or names the pipe, socket or file fd 1 is open on
 * (/dev/stdout, /proc/self/fd/1, the file stdout was redirected to); a
 * character device (/dev/null, a terminal) is not counted. */
int outfile_is_stdout(const char *path);

/* The whole of data[0..len) to path through outfile_open/commit. */
int outfile_write_all(const char *path, const void *data, size_t len, int flags, char *err, size_t errlen);
#endif
