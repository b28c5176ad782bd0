/* fmu_unzip.c: unpack an FMU (a ZIP archive) into a directory (fmu_unzip.h).
 *
 * The archive is read whole; the end-of-central-directory record gives the central
 * directory, each of its entries the local header and the data (APPNOTE.TXT 4.3).
 */
#define _POSIX_C_SOURCE 200809L
#include "fmu_unzip.h"

#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <zlib.h>

#define SIG_EOCD 0x06054b50u
#define SIG_CENTRAL 0x02014b50u
#define SIG_LOCAL 0x04034b50u

static unsigned u16(const unsigned char *p) { return (unsigned)p[0] | (unsigned)p[1] << 8; }
static uint32_t u32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static int fail(char *err, size_t n, const char *zip, const char *what, const char *entry)
{
    if (entry)
        snprintf(err, n, "cannot unpack %s: entry '%s': %s", zip, entry, what);
    else
        snprintf(err, n, "cannot unpack %s: %s", zip, what);
    return -1;
}

/* The whole file in a malloc'ed buffer (*size bytes); NULL with errno set otherwise. */
static unsigned char *read_all(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    unsigned char *buf = NULL;
    long len;
    if (!f)
        return NULL;
    if (fseek(f, 0, SEEK_END) == 0 && (len = ftell(f)) >= 0 && fseek(f, 0, SEEK_SET) == 0) {
        buf = malloc(len > 0 ? (size_t)len : 1);
        if (buf && fread(buf, 1, (size_t)len, f) != (size_t)len) {
            free(buf);
            buf = NULL;
            errno = EIO;
        }
        *size = (size_t)len;
    }
    fclose(f);
    return buf;
}

/* A safe relative name: not empty, not absolute, no "." or ".." component, no backslash. */
static int safe_name(const char *name)
{
    const char *p = name;
    if (!*name || *name == '/' || strchr(name, '\\'))
        return 0;
    while (*p) {
        const char *end = strchr(p, '/');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        if ((len == 1 && p[0] == '.') || (len == 2 && p[0] == '.' && p[1] == '.'))
            return 0;
        if (!end)
            break;
        p = end + 1;
    }
    return 1;
}

/* mkdir -p of every directory in path up to (not including) its last component, or
 * of the whole path if whole is set. */
static int make_dirs(char *path, int whole)
{
    char *p;
    for (p = path + 1; *p; p++) {
        if (*p == '/') {
            *p = '\0';
            if (mkdir(path, 0755) != 0 && errno != EEXIST) {
                *p = '/';
                return -1;
            }
            *p = '/';
        }
    }
    if (whole && mkdir(path, 0755) != 0 && errno != EEXIST)
        return -1;
    return 0;
}

static int inflate_raw(const unsigned char *in, size_t n_in, unsigned char *out, size_t n_out)
{
    z_stream z;
    int rc;
    memset(&z, 0, sizeof z);
    if (inflateInit2(&z, -MAX_WBITS) != Z_OK)
        return -1;
    z.next_in = (Bytef *)in;
    z.avail_in = (uInt)n_in;
    z.next_out = out;
    z.avail_out = (uInt)n_out;
    rc = inflate(&z, Z_FINISH);
    inflateEnd(&z);
    return (rc == Z_STREAM_END && z.total_out == n_out) ? 0 : -1;
}

int fmu_unzip(const char *zip_path, const char *dir, char *err, size_t errlen)
{
    size_t size = 0, pos, cd, cd_end, i, count;
    unsigned char *buf = read_all(zip_path, &size);
    int rc = -1;
    if (!buf) {
        char why[256];
        snprintf(why, sizeof why, "%s", strerror(errno));
        return fail(err, errlen, zip_path, why, NULL);
    }
    /* the end-of-central-directory record: its signature, searched from the end */
    if (size < 22) {
        fail(err, errlen, zip_path, "not a ZIP archive (too short)", NULL);
        goto done;
    }
    pos = size - 22;
    for (;;) {
        if (u32(buf + pos) == SIG_EOCD)
            break;
        if (pos == 0 || size - pos > 22 + 65535) {
            fail(err, errlen, zip_path, "not a ZIP archive (no end of central directory)", NULL);
            goto done;
        }
        pos--;
    }
    count = u16(buf + pos + 10);
    cd = u32(buf + pos + 16);
    cd_end = cd + u32(buf + pos + 12);
    if (count == 0xFFFF || cd == 0xFFFFFFFFu || cd_end > pos) {
        fail(err, errlen, zip_path, "ZIP64 or damaged central directory", NULL);
        goto done;
    }
    for (i = 0, pos = cd; i < count; i++) {
        unsigned method, flags, n_name, n_extra, n_comment;
        uint32_t crc, n_comp, n_plain, local;
        char name[1024], path[4096];
        const unsigned char *data;
        unsigned char *plain;
        FILE *f;
        if (pos + 46 > cd_end || u32(buf + pos) != SIG_CENTRAL) {
            fail(err, errlen, zip_path, "damaged central directory", NULL);
            goto done;
        }
        flags = u16(buf + pos + 8);
        method = u16(buf + pos + 10);
        crc = u32(buf + pos + 16);
        n_comp = u32(buf + pos + 20);
        n_plain = u32(buf + pos + 24);
        n_name = u16(buf + pos + 28);
        n_extra = u16(buf + pos + 30);
        n_comment = u16(buf + pos + 32);
        local = u32(buf + pos + 42);
        if (pos + 46 + n_name > cd_end || n_name >= sizeof name) {
            fail(err, errlen, zip_path, "damaged central directory (entry name)", NULL);
            goto done;
        }
        memcpy(name, buf + pos + 46, n_name);
        name[n_name] = '\0';
        pos += 46 + n_name + n_extra + n_comment;
        if (memchr(name, '\0', n_name) || !safe_name(name)) {
            fail(err, errlen, zip_path, "unsafe entry name (absolute, '..' or '\\')", name);
            goto done;
        }
        if (snprintf(path, sizeof path, "%s/%s", dir, name) >= (int)sizeof path) {
            fail(err, errlen, zip_path, "path too long", name);
            goto done;
        }
        if (name[n_name - 1] == '/') { /* a directory */
            path[strlen(path) - 1] = '\0';
            if (make_dirs(path, 1) != 0) {
                fail(err, errlen, zip_path, strerror(errno), name);
                goto done;
            }
            continue;
        }
        if (flags & 1u) {
            fail(err, errlen, zip_path, "encrypted", name);
            goto done;
        }
        if ((size_t)local + 30 > size || u32(buf + local) != SIG_LOCAL) {
            fail(err, errlen, zip_path, "damaged local header", name);
            goto done;
        }
        data = buf + local + 30 + u16(buf + local + 26) + u16(buf + local + 28);
        if (data + n_comp > buf + size) {
            fail(err, errlen, zip_path, "data beyond the end of the archive", name);
            goto done;
        }
        plain = malloc(n_plain ? n_plain : 1);
        if (!plain) {
            fail(err, errlen, zip_path, "out of memory", name);
            goto done;
        }
        if (method == 0 && n_comp == n_plain) {
            memcpy(plain, data, n_plain);
        } else if (method != 8 || inflate_raw(data, n_comp, plain, n_plain) != 0) {
            free(plain);
            fail(err, errlen, zip_path, method == 8 ? "corrupt deflate data" : "unsupported compression method", name);
            goto done;
        }
        if ((uint32_t)crc32(crc32(0L, Z_NULL, 0), plain, n_plain) != crc) {
            free(plain);
            fail(err, errlen, zip_path, "CRC-32 mismatch", name);
            goto done;
        }
        if (make_dirs(path, 0) != 0 || !(f = fopen(path, "wb"))) {
            free(plain);
            fail(err, errlen, zip_path, strerror(errno), name);
            goto done;
        }
        if (fwrite(plain, 1, n_plain, f) != n_plain) {
            fclose(f);
            free(plain);
            fail(err, errlen, zip_path, "write failed", name);
            goto done;
        }
        fclose(f);
        free(plain);
    }
    rc = 0;
done:
    free(buf);
    return rc;
}
