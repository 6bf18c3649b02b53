/* Output files that are complete or absent; see outfile.h. */
#define _GNU_SOURCE /* fopencookie: the stream's own write records the first errno */
#include "outfile.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Temporaries still open, removed at exit and on a fatal signal (a tool
 * that dies half-way through a write leaves no ".NAME.XXXXXX" behind). */
static outfile *pending[16];
static int pending_hooked;
static int default_flags;
static int stdout_closed; /* fd 1 was closed when the program started */

void outfile_set_default_flags(int flags)
{
    default_flags = flags;
}

/* Every tool links this file: before main, a closed fd 0, 1 or 2 gets
 * /dev/null, so the next file a tool opens cannot take it (and receive
 * what the tool prints, or a "-" output); "-" is then refused. */
#if defined(__GNUC__) || defined(__clang__)
__attribute__((constructor))
#endif
static void guard_std_fds(void)
{
    int fd;
    for (fd = 0; fd <= 2; fd++) {
        int n;
        if (fcntl(fd, F_GETFD) != -1 || errno != EBADF)
            continue;
        if (fd == STDOUT_FILENO)
            stdout_closed = 1;
        n = open("/dev/null", fd == 0 ? O_RDONLY : O_WRONLY);
        if (n >= 0 && n != fd) { /* cannot happen: the lowest free fd is fd */
            dup2(n, fd);
            close(n);
        }
    }
}

/* async-signal-safe: unlink only */
static void remove_pending(void)
{
    size_t i;
    for (i = 0; i < sizeof pending / sizeof *pending; i++)
        if (pending[i] != NULL && pending[i]->tmp[0] != '\0')
            unlink(pending[i]->tmp);
}

void outfile_fatal_signal(int sig)
{
    struct sigaction sa;
    remove_pending();
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = SIG_DFL;
    sigemptyset(&sa.sa_mask);
    sigaction(sig, &sa, NULL);
    raise(sig); /* delivered when the handler returns: the default action */
}

/* The signals whose default action ends the program and that a tool can be
 * sent or get from its surroundings (a terminal hanging up, a timer, a
 * reader gone, a CPU limit); program errors (SEGV, ABRT, ...) are not
 * caught. Only those left at their default are taken: a tool's own handler
 * (dhpsf-stream's INT/TERM) and an ignored signal stay as they are. SIGXFSZ
 * (a write beyond ulimit -f) is ignored instead, so the write fails with
 * EFBIG and is reported like any other write error. */
static void hook_signals(void)
{
    static const int fatal[] = {SIGHUP, SIGINT,  SIGQUIT,   SIGTERM, SIGUSR1, SIGUSR2,
                                SIGALRM, SIGPIPE, SIGVTALRM, SIGPROF, SIGXCPU,
#ifdef SIGPOLL
                                SIGPOLL,
#endif
#ifdef SIGPWR
                                SIGPWR,
#endif
    };
    struct sigaction sa, old;
    size_t i;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = outfile_fatal_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    for (i = 0; i < sizeof fatal / sizeof *fatal; i++)
        if (sigaction(fatal[i], NULL, &old) == 0 && old.sa_handler == SIG_DFL)
            sigaction(fatal[i], &sa, NULL);
    if (sigaction(SIGXFSZ, NULL, &old) == 0 && old.sa_handler == SIG_DFL)
        signal(SIGXFSZ, SIG_IGN);
}

static void track(outfile *o, int on)
{
    size_t i;
    if (on && !pending_hooked) {
        pending_hooked = atexit(remove_pending) == 0;
        hook_signals();
    }
    for (i = 0; i < sizeof pending / sizeof *pending; i++)
        if (on ? pending[i] == NULL : pending[i] == o) {
            pending[i] = on ? o : NULL;
            return;
        }
}

static ssize_t cookie_write(void *c, const char *buf, size_t n)
{
    outfile *o = c;
    size_t done = 0;
    if (o->err != 0)
        return -1;
    while (done < n) {
        ssize_t w = write(o->fd, buf + done, n - done);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0) {
            o->err = w < 0 ? errno : EIO;
            return done > 0 ? (ssize_t)done : -1;
        }
        done += (size_t)w;
    }
    return (ssize_t)n;
}

static int cookie_close(void *c)
{
    outfile *o = c;
    if (o->fd != STDOUT_FILENO && close(o->fd) != 0 && o->err == 0)
        o->err = errno;
    o->fd = -1;
    return o->err != 0 ? -1 : 0;
}

static const char *kind_of(mode_t m)
{
    if (S_ISCHR(m))
        return "a character device";
    if (S_ISFIFO(m))
        return "a FIFO";
    if (S_ISSOCK(m))
        return "a socket";
    return NULL;
}

static int fail(outfile *o, int e, char *err, size_t errlen, const char *what)
{
    snprintf(err, errlen, "%s: %s", o->path, what ? what : strerror(e));
    return -1;
}

static int open_stream(outfile *o, char *err, size_t errlen)
{
    cookie_io_functions_t io = {NULL, cookie_write, NULL, cookie_close};
    o->f = fopencookie(o, "wb", io);
    if (o->f == NULL) {
        int e = errno;
        if (o->fd != STDOUT_FILENO)
            close(o->fd);
        if (o->tmp[0] != '\0')
            unlink(o->tmp);
        return fail(o, e, err, errlen, NULL);
    }
    track(o, 1);
    return 0;
}

int outfile_open(outfile *o, const char *path, int flags, char *err, size_t errlen)
{
    struct stat st;
    const char *base;
    size_t dirlen;
    int have;

    memset(o, 0, sizeof *o);
    o->fd = -1;
    o->sync = !((flags | default_flags) & OUTFILE_NOSYNC);
    if (strlen(path) >= sizeof o->path) {
        snprintf(err, errlen, "%.64s...: %s", path, strerror(ENAMETOOLONG));
        return -1;
    }
    strcpy(o->path, path);

    if (strcmp(path, "-") == 0) {
        if (stdout_closed)
            return fail(o, 0, err, errlen, "standard output was closed when the program started: not written");
        fflush(stdout);
        o->kind = "standard output";
        o->fd = STDOUT_FILENO;
        /* a pipe, a terminal or /dev/null cannot be synced; a file can */
        if (fstat(o->fd, &st) != 0 || !S_ISREG(st.st_mode))
            o->sync = 0;
        return open_stream(o, err, errlen);
    }
    if (lstat(path, &st) == 0) {
        have = 1;
        if (S_ISLNK(st.st_mode)) {
            char real[PATH_MAX];
            if (realpath(path, real) == NULL) {
                int e = errno;
                /* /dev/stdout, /proc/self/fd/N: a link to a pipe or a
                 * socket ("pipe:[123]") that no path names; open() follows
                 * it, so it is written in place like the node itself */
                if (stat(path, &st) == 0 && !S_ISREG(st.st_mode) && !S_ISDIR(st.st_mode)) {
                    strcpy(o->dest, path);
                    goto in_place;
                }
                snprintf(err, errlen, "%s: a symbolic link to a missing file (%s): not written", path,
                         strerror(e));
                return -1;
            }
            if (strlen(real) >= sizeof o->dest || stat(real, &st) != 0)
                return fail(o, errno ? errno : ENAMETOOLONG, err, errlen, NULL);
            strcpy(o->dest, real);
        } else {
            strcpy(o->dest, path);
        }
    } else if (errno == ENOENT) {
        have = 0;
        strcpy(o->dest, path);
    } else {
        return fail(o, errno, err, errlen, NULL);
    }

    if (have && S_ISDIR(st.st_mode))
        return fail(o, EISDIR, err, errlen, NULL);
    if (have && !S_ISREG(st.st_mode)) {
in_place:
        o->kind = kind_of(st.st_mode);
        if (o->kind == NULL) /* a block device: never written over */
            return fail(o, 0, err, errlen, "a block device: not written");
        /* in place: no O_CREAT, no O_TRUNC — the node stays what it was */
        o->fd = open(o->dest, O_WRONLY | O_NOCTTY);
        if (o->fd < 0)
            return fail(o, errno, err, errlen, NULL);
        o->sync = 0;
        return open_stream(o, err, errlen);
    }

    base = strrchr(o->dest, '/');
    base = base ? base + 1 : o->dest;
    dirlen = (size_t)(base - o->dest);
    if (*base == '\0')
        return fail(o, EISDIR, err, errlen, NULL);
    if ((size_t)snprintf(o->tmp, sizeof o->tmp, "%.*s.%s.XXXXXX", (int)dirlen, o->dest, base) >= sizeof o->tmp) {
        o->tmp[0] = '\0';
        return fail(o, ENAMETOOLONG, err, errlen, NULL);
    }
    o->fd = mkstemp(o->tmp);
    if (o->fd < 0) {
        int e = errno;
        o->tmp[0] = '\0';
        return fail(o, e, err, errlen, NULL);
    }
    {
        /* the permissions a plain fopen would give (or the replaced file's) */
        mode_t mode;
        if (have) {
            mode = st.st_mode & 07777;
        } else {
            mode_t mask = umask(0);
            umask(mask);
            mode = 0666 & ~mask;
        }
        (void)fchmod(o->fd, mode);
    }
    return open_stream(o, err, errlen);
}

static void sync_dir(const char *dest)
{
    char dir[OUTFILE_PATH_MAX];
    const char *slash = strrchr(dest, '/');
    int fd;
    if (slash == NULL)
        strcpy(dir, ".");
    else
        snprintf(dir, sizeof dir, "%.*s", (int)(slash - dest) + (slash == dest), dest);
    fd = open(dir, O_RDONLY | O_DIRECTORY);
    if (fd >= 0) {
        (void)fsync(fd);
        close(fd);
    }
}

int outfile_commit(outfile *o, char *err, size_t errlen)
{
    int e = 0;
    if (o->f == NULL)
        return fail(o, EBADF, err, errlen, NULL);
    if (fflush(o->f) != 0 || ferror(o->f))
        e = o->err ? o->err : EIO;
    /* EINVAL, EROFS: a file that cannot be synced (not an error to report) */
    if (e == 0 && o->sync && o->fd >= 0 && fsync(o->fd) != 0 && errno != EINVAL && errno != EROFS)
        e = errno;
    if (fclose(o->f) != 0 && e == 0)
        e = o->err ? o->err : EIO;
    o->f = NULL;
    if (e == 0 && o->tmp[0] != '\0' && rename(o->tmp, o->dest) != 0)
        e = errno;
    if (o->tmp[0] != '\0') {
        if (e != 0)
            unlink(o->tmp);
        else if (o->sync)
            sync_dir(o->dest);
    }
    track(o, 0);
    o->tmp[0] = '\0';
    if (e == 0)
        return 0;
    if (o->kind != NULL)
        snprintf(err, errlen, "%s: %s (%s, written in place: it may hold part of the output)", o->path,
                 strerror(e), o->kind);
    else
        snprintf(err, errlen, "%s: %s (not written; the target is unchanged)", o->path, strerror(e));
    return -1;
}

void outfile_abort(outfile *o)
{
    if (o->f != NULL)
        fclose(o->f);
    o->f = NULL;
    if (o->tmp[0] != '\0')
        unlink(o->tmp);
    o->tmp[0] = '\0';
    track(o, 0);
}

int outfile_is_stdout(const char *path)
{
    struct stat a, b;
    if (strcmp(path, "-") == 0)
        return 1;
    /* a character device (/dev/null, a terminal) takes whatever comes */
    return !stdout_closed && stat(path, &a) == 0 && fstat(STDOUT_FILENO, &b) == 0 && a.st_dev == b.st_dev &&
           a.st_ino == b.st_ino && !S_ISCHR(b.st_mode);
}

int outfile_write_all(const char *path, const void *data, size_t len, int flags, char *err, size_t errlen)
{
    outfile o;
    if (outfile_open(&o, path, flags, err, errlen) != 0)
        return -1;
    /* a short write sets the stream's error, which the commit reports */
    (void)fwrite(data, 1, len, o.f);
    return outfile_commit(&o, err, errlen);
}
