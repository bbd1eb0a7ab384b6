/* PNG writing and reading with libpng. Errors inside libpng longjmp back here, so every
   resource is held in a variable the recovery path can release. */
#include "image.h"
#include "files.h"
#include "lavalamp/error.h"

#include <errno.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define IMAGE_MAX_SIDE 65536

/* libpng's messages go to err (the jump is made by png_jmpbuf's owner). */
typedef struct png_msg {
    char text[256];
} png_msg;

static void on_png_error(png_structp png, png_const_charp msg)
{
    png_msg *m = png_get_error_ptr(png);
    if (m)
        snprintf(m->text, sizeof m->text, "%s", msg);
    png_longjmp(png, 1);
}

static void on_png_warning(png_structp png, png_const_charp msg)
{
    (void)png;
    (void)msg;
}

static int write_png_stream(FILE *f, const unsigned char *rgb, int width, int height,
                            png_msg *msg)
{
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, msg, on_png_error,
                                              on_png_warning);
    if (!png) {
        snprintf(msg->text, sizeof msg->text, "out of memory");
        return -1;
    }
    png_infop info = png_create_info_struct(png);
    if (!info) {
        png_destroy_write_struct(&png, NULL);
        snprintf(msg->text, sizeof msg->text, "out of memory");
        return -1;
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        return -1;
    }
    png_init_io(png, f);
    /* Fast compression: stills come from benchmarks and smoke tests, not archives. */
    png_set_compression_level(png, 3);
    png_set_IHDR(png, info, (png_uint_32)width, (png_uint_32)height, 8, PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    size_t stride = (size_t)width * 3;
    for (int y = 0; y < height; y++)
        png_write_row(png, (png_const_bytep)(rgb + (size_t)y * stride));
    png_write_end(png, info);
    png_destroy_write_struct(&png, &info);
    return 0;
}

int lava_image_write_png(const char *path, const unsigned char *rgb, int width, int height,
                         char *err, size_t err_size)
{
    if (!path || !*path || !rgb) {
        lava_fail(err, err_size, "cannot write image: no %s given", rgb ? "path" : "pixels");
        return -1;
    }
    if (width <= 0 || height <= 0 || width > IMAGE_MAX_SIDE || height > IMAGE_MAX_SIDE) {
        lava_fail(err, err_size, "cannot write %s: bad image size %dx%d", path, width, height);
        return -1;
    }
    lava_file_out out;
    if (lava_file_out_begin(&out, path, 0, err, err_size) != 0)
        return -1;
    png_msg msg = { "" };
    if (write_png_stream(out.f, rgb, width, height, &msg) != 0) {
        int write_errno = ferror(out.f) ? errno : 0;
        lava_file_out_abandon(&out);
        lava_fail(err, err_size, "cannot write %s: %s", path,
                  write_errno ? strerror(write_errno)
                  : msg.text[0] ? msg.text : "PNG encoder failed");
        return -1;
    }
    return lava_file_out_commit(&out, err, err_size);
}

int lava_image_read_png(const char *path, unsigned char **rgb, int *width, int *height,
                        char *err, size_t err_size)
{
    if (!rgb || !width || !height) {
        lava_fail(err, err_size, "cannot read image: no output given");
        return -1;
    }
    *rgb = NULL;
    *width = *height = 0;
    if (!path) {
        lava_fail(err, err_size, "cannot read image: no path given");
        return -1;
    }
    FILE *f = fopen(path, "rb");
    if (!f) {
        lava_fail(err, err_size, "cannot read %s: %s", path, strerror(errno));
        return -1;
    }
    unsigned char sig[8];
    if (fread(sig, 1, sizeof sig, f) != sizeof sig || png_sig_cmp(sig, 0, sizeof sig) != 0) {
        fclose(f);
        lava_fail(err, err_size, "cannot read %s: not a PNG file", path);
        return -1;
    }
    png_msg msg = { "" };
    png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &msg, on_png_error,
                                             on_png_warning);
    png_infop info = png ? png_create_info_struct(png) : NULL;
    if (!png || !info) {
        png_destroy_read_struct(&png, NULL, NULL);
        fclose(f);
        lava_fail(err, err_size, "cannot read %s: out of memory", path);
        return -1;
    }
    /* volatile: assigned after setjmp and needed on the error path. */
    unsigned char *volatile pixels = NULL;
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_read_struct(&png, &info, NULL);
        fclose(f);
        free(pixels);
        lava_fail(err, err_size, "cannot read %s: %s", path,
                  msg.text[0] ? msg.text : "corrupt PNG");
        return -1;
    }
    png_init_io(png, f);
    png_set_sig_bytes(png, sizeof sig);
    png_set_user_limits(png, IMAGE_MAX_SIDE, IMAGE_MAX_SIDE);
    png_read_info(png, info);
    png_uint_32 w = png_get_image_width(png, info), h = png_get_image_height(png, info);
    int type = png_get_color_type(png, info), depth = png_get_bit_depth(png, info);
    /* Normalise every PNG flavour to 8-bit RGB. */
    if (type == PNG_COLOR_TYPE_PALETTE)
        png_set_palette_to_rgb(png);
    if (type == PNG_COLOR_TYPE_GRAY && depth < 8)
        png_set_expand_gray_1_2_4_to_8(png);
    if (png_get_valid(png, info, PNG_INFO_tRNS))
        png_set_tRNS_to_alpha(png);
    if (depth == 16)
        png_set_strip_16(png);
    if (type == PNG_COLOR_TYPE_GRAY || type == PNG_COLOR_TYPE_GRAY_ALPHA)
        png_set_gray_to_rgb(png);
    png_set_strip_alpha(png);
    int passes = png_set_interlace_handling(png);
    png_read_update_info(png, info);
    if (png_get_rowbytes(png, info) != (size_t)w * 3) {
        snprintf(msg.text, sizeof msg.text, "unsupported pixel format");
        png_longjmp(png, 1);
    }
    pixels = malloc((size_t)w * h * 3);
    if (!pixels) {
        snprintf(msg.text, sizeof msg.text, "out of memory for %ux%u pixels", (unsigned)w,
                 (unsigned)h);
        png_longjmp(png, 1);
    }
    /* Interlaced images fill each row over several passes of the same buffer. */
    for (int p = 0; p < passes; p++)
        for (png_uint_32 y = 0; y < h; y++)
            png_read_row(png, pixels + (size_t)y * w * 3, NULL);
    png_read_end(png, NULL);
    png_destroy_read_struct(&png, &info, NULL);
    fclose(f);
    *rgb = pixels;
    *width = (int)w;
    *height = (int)h;
    return 0;
}
