/* The luma of a rectangle of a JPEG image, decoded through libjpeg-turbo's own API so that
 * decoding stops after the rectangle's last row: the entropy-coded data below it is never
 * read (TurboJPEG 3's cropping entropy-decodes every row below the crop too, to finish
 * the image). Rows above the rectangle are entropy-decoded and skipped
 * (jpeg_skip_scanlines), columns outside it not transformed (jpeg_crop_scanline).
 * Errors and warnings come back as a message, never as an exit: libjpeg's error_exit
 * longjmps back here. */
#include <setjmp.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "jpeglib.h"

struct omni_error {
  struct jpeg_error_mgr pub;
  jmp_buf jump;
  char *msg;
  size_t msg_len;
  int warned;
};

static void omni_keep_message(j_common_ptr cinfo) {
  struct omni_error *e = (struct omni_error *)cinfo->err;
  char buf[JMSG_LENGTH_MAX];
  (*cinfo->err->format_message)(cinfo, buf);
  if (e->msg_len > 0) {
    strncpy(e->msg, buf, e->msg_len - 1);
    e->msg[e->msg_len - 1] = '\0';
  }
}

static void omni_error_exit(j_common_ptr cinfo) {
  omni_keep_message(cinfo);
  longjmp(((struct omni_error *)cinfo->err)->jump, 1);
}

/* A warning (level -1: damaged data that decoded partly) is kept as the error; trace
 * messages (level >= 0) are ignored. */
static void omni_emit_message(j_common_ptr cinfo, int level) {
  struct omni_error *e = (struct omni_error *)cinfo->err;
  if (level < 0 && !e->warned) {
    e->warned = 1;
    omni_keep_message(cinfo);
  }
}

/* Decodes rows [y, y + h) of the image's luma, columns from x (moved down to the iMCU
 * boundary) over at least w, into out (capacity out_cap bytes; rows of *w_out bytes).
 * Returns 0 with *x_out, *w_out the columns decoded, or -1 with msg set. */
int omni_jpeg_gray_rows(const unsigned char *data, unsigned long len, unsigned int x,
                        unsigned int y, unsigned int w, unsigned int h,
                        unsigned char *out, size_t out_cap, unsigned int *x_out,
                        unsigned int *w_out, char *msg, size_t msg_len) {
  struct jpeg_decompress_struct cinfo;
  struct omni_error err;
  /* volatile: read after a longjmp. */
  volatile int created = 0;
  memset(&err, 0, sizeof err);
  err.msg = msg;
  err.msg_len = msg_len;
  if (msg_len > 0) msg[0] = '\0';
  cinfo.err = jpeg_std_error(&err.pub);
  err.pub.error_exit = omni_error_exit;
  err.pub.emit_message = omni_emit_message;
  if (setjmp(err.jump)) {
    if (created) jpeg_destroy_decompress(&cinfo);
    return -1;
  }
  jpeg_create_decompress(&cinfo);
  created = 1;
  jpeg_mem_src(&cinfo, data, len);
  jpeg_read_header(&cinfo, TRUE);
  cinfo.out_color_space = JCS_GRAYSCALE;
  jpeg_start_decompress(&cinfo);
  if (w == 0 || h == 0 || x >= cinfo.output_width || y >= cinfo.output_height ||
      h > cinfo.output_height - y) {
    snprintf(msg, msg_len, "crop %ux%u at (%u, %u) outside the %ux%u image", w, h, x, y,
             cinfo.output_width, cinfo.output_height);
    jpeg_destroy_decompress(&cinfo);
    return -1;
  }
  JDIMENSION xoff = x, width = w;
  if (width > cinfo.output_width - xoff) width = cinfo.output_width - xoff;
  jpeg_crop_scanline(&cinfo, &xoff, &width);
  if ((size_t)width * h > out_cap) {
    snprintf(msg, msg_len, "crop of %u columns x %u rows for a buffer of %zu bytes", width,
             h, out_cap);
    jpeg_destroy_decompress(&cinfo);
    return -1;
  }
  if (y > 0 && jpeg_skip_scanlines(&cinfo, y) != y) {
    snprintf(msg, msg_len, "could not skip to row %u", y);
    jpeg_destroy_decompress(&cinfo);
    return -1;
  }
  while (cinfo.output_scanline < y + h) {
    JSAMPROW row = out + (size_t)(cinfo.output_scanline - y) * width;
    if (jpeg_read_scanlines(&cinfo, &row, 1) != 1) {
      /* Not with a memory source (it pads a short image and warns), but never loop. */
      snprintf(msg, msg_len, "no row %u from the decoder", cinfo.output_scanline);
      jpeg_destroy_decompress(&cinfo);
      return -1;
    }
  }
  /* The rows below are not needed: stop without reading them. */
  jpeg_destroy_decompress(&cinfo);
  if (err.warned) return -1;
  *x_out = xoff;
  *w_out = width;
  return 0;
}
