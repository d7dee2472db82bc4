/* Rendering: a job prepared once from its settings and inputs, then any
 * frame of it into the caller's buffer. */
#ifndef LITBLIT_RENDERER_H
#define LITBLIT_RENDERER_H

#include <stddef.h>
#include <stdint.h>

#include <litblit/inputs.h>
#include <litblit/report.h>
#include <litblit/settings.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct lb_renderer lb_renderer;

/* Prepare a job, as litblit render does before its first frame: the
 * exemplar's base and detail separation, and for a one-map job the
 * map's decode and clustering, which every frame reuses. n_maps is 1 for
 * a job that turns the light over one map (its settings' "frames"
 * frames), or the number of frames of a sequence, one map each (all of
 * one size; "frames" is then n_maps unless the settings say otherwise,
 * which is an error).
 *
 * The renderer copies the settings and takes what it needs of the
 * exemplar, which may be freed afterwards; it borrows the maps, which
 * must outlive it unchanged. Warnings about the inputs (a map whose
 * normals look flipped, a painting that shows few of the normals the
 * map needs) go into the report. NULL, with the report saying what is
 * wrong with which input or setting. */
lb_renderer *lb_renderer_new(const lb_settings *settings,
			     const lb_exemplar *exemplar,
			     const lb_normals *const *maps, size_t n_maps,
			     lb_report *report);

/* The number of frames and the size of each, in pixels (the maps'). */
int lb_renderer_frames(const lb_renderer *r);
int lb_renderer_width(const lb_renderer *r);
int lb_renderer_height(const lb_renderer *r);

/* Render frame `frame` (0 .. frames - 1) of the final layer into rgba:
 * width x height 8-bit RGBA pixels, straight alpha, row y at rgba + y *
 * stride (stride >= 4 * width), transparent where the map shows no
 * figure. The bytes are those of litblit render's frame_NNNN.png at
 * output.bit_depth 8. Safe to call from many threads at once. A sequence
 * frame decodes its map first: a map that does not decode fails with
 * the report naming it. LB_STATUS_OK, or the status of the failure. */
lb_status lb_renderer_render(const lb_renderer *r, int frame, uint8_t *rgba,
			     size_t stride, lb_report *report);

/* lb_renderer_render of any layer the settings' "layers" hold ("final",
 * "base", "detail", "clusters", "labels", "guidance"), at `depth` bits a
 * sample (8: uint8_t; 16: uint16_t in host order; stride >= 4 * width *
 * depth / 8). A layer rendered at another depth than the renderer's is
 * converted (16 to 8 rounds, 8 to 16 multiplies by 257); a one-channel
 * layer (labels) is repeated into R, G and B with alpha opaque. A layer
 * the settings do not hold fails with LB_STATUS_INVALID naming it. */
lb_status lb_renderer_render_layer(const lb_renderer *r, int frame,
				   const char *layer, void *rgba,
				   size_t stride, int depth,
				   lb_report *report);

/* Free the renderer; NULL is a no-op. */
void lb_renderer_free(lb_renderer *r);

/* Write RGBA pixels (as lb_renderer_render_layer fills them: w x h,
 * `depth` 8 or 16) to a PNG file at zlib level 0..9, atomically (a
 * temporary file renamed over path). LB_STATUS_OK, or the status of the
 * failure, the report naming the file. */
lb_status lb_write_png(const char *path, const void *rgba, int w, int h,
		       size_t stride, int depth, int level, lb_report *report);

#ifdef __cplusplus
}
#endif

#endif
