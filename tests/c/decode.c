/* decode: a C program that links libgcz.a and decodes a .gcz to stdout.
 *
 *   decode FILE.gcz                  all lines, through a seekable decoder
 *   decode FILE.gcz --no-seek        read callback only (a pipe, a serial stream)
 *   decode FILE.gcz --from-layer N   from the first line of layer N
 *   decode FILE.gcz --from-line N    from line N (0-based)
 *   decode FILE.gcz --resume K       K lines, save the position, close, reopen,
 *                                    resume from the saved position (power loss)
 *
 * Exit status: 0 ok, 2 bad input (message on stderr), 1 usage / I/O.
 * Built and run by crates/capi/tests/c_program.rs, or by tests/c/run.sh.
 */
#define _POSIX_C_SOURCE 200809L
#define _FILE_OFFSET_BITS 64
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>

#include "gcz.h"

static ptrdiff_t read_cb(void *user, uint8_t *buf, size_t len) {
    FILE *f = (FILE *)user;
    size_t got = fread(buf, 1, len, f);
    if (got == 0 && ferror(f)) return -1;
    return (ptrdiff_t)got;
}

static int64_t seek_cb(void *user, int64_t offset, int whence) {
    FILE *f = (FILE *)user;
    int w = whence == 0 ? SEEK_SET : whence == 1 ? SEEK_CUR : SEEK_END;
    if (fseeko(f, (off_t)offset, w) != 0) return -1;
    return (int64_t)ftello(f);
}

static gcz_decoder *open_file(const char *path, FILE **fp, int seekable) {
    *fp = fopen(path, "rb");
    if (!*fp) {
        perror(path);
        exit(1);
    }
    gcz_decoder *d = gcz_open(read_cb, seekable ? seek_cb : NULL, *fp);
    if (!d) {
        fprintf(stderr, "decode: %s: %s\n", path, gcz_last_error(NULL));
        exit(2);
    }
    return d;
}

static int fail(gcz_decoder *d, const char *what) {
    const char *e = gcz_last_error(d);
    fprintf(stderr, "decode: %s: %s\n", what, e ? e : "(no message)");
    return 2;
}

/* Writes up to `max` lines (all if max < 0); returns 1 at the end, 0 if
 * stopped by max, -1 on error. */
static int pump(gcz_decoder *d, long max) {
    const uint8_t *line;
    size_t len;
    long n = 0;
    while (max < 0 || n < max) {
        int r = gcz_next_line(d, &line, &len);
        if (r < 0) return -1;
        if (r == 0) return 1;
        if (fwrite(line, 1, len, stdout) != len) return -1;
        n++;
    }
    return 0;
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: decode FILE.gcz [--no-seek | --from-layer N | --from-line N | --resume K]\n");
        return 1;
    }
    const char *path = argv[1];
    const char *opt = argc > 2 ? argv[2] : "";
    long long arg = argc > 3 ? atoll(argv[3]) : 0;
    FILE *f;
    gcz_decoder *d = open_file(path, &f, strcmp(opt, "--no-seek") != 0);

    if (strcmp(opt, "--from-layer") == 0 && gcz_seek_to_layer(d, (uint64_t)arg) != 0)
        return fail(d, "seek to layer");
    if (strcmp(opt, "--from-line") == 0 && gcz_seek_to_line(d, (uint64_t)arg) != 0)
        return fail(d, "seek to line");
    if (strcmp(opt, "--resume") == 0) {
        int r = pump(d, (long)arg);
        if (r < 0) return fail(d, "decode");
        gcz_position_t p;
        if (gcz_position(d, &p) != 0) return fail(d, "position");
        fprintf(stderr, "saved: block %llu + %llu, byte %llu, line %llu, layer %llu\n",
                (unsigned long long)p.block, (unsigned long long)p.offset_in_block,
                (unsigned long long)p.offset, (unsigned long long)p.line,
                (unsigned long long)p.layer);
        gcz_close(d);
        fclose(f);
        /* "Power loss": a new decoder resumes from the saved position. */
        d = open_file(path, &f, 1);
        if (gcz_seek_to_position(d, &p) != 0) return fail(d, "resume");
    }
    if (pump(d, -1) < 0) return fail(d, "decode");
    gcz_close(d);
    fclose(f);
    return fflush(stdout) == 0 ? 0 : 1;
}
