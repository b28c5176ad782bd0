/* fmu_unzip.h: unpack an FMU (a ZIP archive) into a directory.
 *
 * What FMUs use of ZIP: entries stored or deflated (zlib's raw inflate), no
 * encryption, no ZIP64.  Every entry's CRC-32 is checked; an entry whose name is
 * absolute or climbs out of the directory ("..") is refused.  Plain C99 + POSIX.
 */
#ifndef FMU_UNZIP_H
#define FMU_UNZIP_H

#include <stddef.h>

/* Unpack the archive at zip_path into the existing directory dir.  Returns 0, or -1
 * with a message in err (what failed, the archive and the entry). */
int fmu_unzip(const char *zip_path, const char *dir, char *err, size_t errlen);

#endif
