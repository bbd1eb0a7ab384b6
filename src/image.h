/* PNG stills: headless frames written atomically (temporary file + rename, so a half-written
   image never appears under the final name) and read back for tests. */
#ifndef LAVA_IMAGE_H
#define LAVA_IMAGE_H

#include <stddef.h>

/* Writes packed RGB8 pixels, top row first, as PNG at path. Returns 0, or -1 with a reason
   in err naming the path (missing directory, directory not writable, disk full...). */
int lava_image_write_png(const char *path, const unsigned char *rgb, int width, int height,
                         char *err, size_t err_size);

/* Reads a PNG of any colour type as packed RGB8, top row first, into a malloc'd buffer the
   caller frees. Returns 0, or -1 with a reason in err. */
int lava_image_read_png(const char *path, unsigned char **rgb, int *width, int *height,
                        char *err, size_t err_size);

#endif
