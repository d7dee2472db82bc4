/* Guides: a target's unit normals with its foreground and coverage, decoded
 * from a normal-map image, and the exemplar's canonical sphere guide. */
#ifndef LB_GUIDE_H
#define LB_GUIDE_H

#include <stdint.h>

#include "error.h"
#include "image.h"
#include "spec.h"

/* What a decode saw of a map's samples before they were normalised, for
 * the checks of core/inspect.h (lb_guide_put_row counts them; a guide made
 * otherwise holds zeros). */
typedef struct lb_guide_stats {
	uint32_t covered;	/* foreground pixels with alpha >= 0.99 (all
				 * foreground pixels of a map without alpha) */
	uint32_t off_unit;	/* those whose decoded vector's length is off 1
				 * by more than LB_GUIDE_UNIT_TOL */
	uint32_t fringe;	/* pixels with alpha in [0.35, 0.85] */
	uint32_t fit[2];	/* fringe pixels whose samples, as they are (0)
				 * or divided by alpha (1), decode to a unit
				 * vector within LB_GUIDE_UNIT_TOL */
	int unpremultiplied;	/* 1: the decode divided by alpha */
} lb_guide_stats;

#define LB_GUIDE_UNIT_TOL 0.1

/* A normal map as data. n holds 3 floats per pixel, unit length on the
 * foreground and (0,0,0) on the background; alpha is the coverage in [0,1]
 * (0 on the background); fg lists the foreground pixel indices in raster
 * order. x points right, y up, z towards the viewer. */
typedef struct lb_guide {
	int w, h;
	float *n;
	float *alpha;
	uint32_t *fg;
	uint32_t nfg;
	int has_alpha;	/* the source map had an alpha channel */
	float *pos;	/* the surface position of every pixel (guide.position,
			 * 3 floats), or NULL: lb_guide_set_position */
	lb_guide_stats stats;	/* of the decode (lb_guide_put_row) */
} lb_guide;

/* How a map's decoded samples become litblit's normals, from the job's
 * guide object: the samples' encoding, the y and z conventions, world
 * space (rotated into the camera's) and the perspective view basis. The
 * zero value is a view-space PNG's: packed, y up, z toward the viewer. */
typedef struct lb_guide_conv {
	int signed_values;	/* n = v; else n = 2v - 1 */
	int flip_y, flip_z;	/* negate y, z of the decoded vector */
	int rotate;		/* then n = m n (world to view) */
	double m[9];		/* row-major */
	int perspective;	/* then n in the pixel's view basis */
	double tan_half_fov;	/* tan(horizontal fov / 2) */
	int fg_by_length;	/* without alpha: foreground is |n| > 0.5,
				 * else any pixel that is not exactly 0 */
	int unpremultiply;	/* the samples of a pixel with alpha in (0, 1)
				 * are divided by alpha first (premultiplied;
				 * guide.alpha, auto decided in io/map.c) */
} lb_guide_conv;

/* The conversion of spec's map `map` (an index into its normals, for the
 * camera of that map) whose samples are floats (EXR: `float_samples`) or
 * integers (PNG). A world-space camera-to-world matrix gives m = R^T, R
 * its rotation with each column normalised (scale removed). 0, or -1 with
 * an LB_EINVAL error naming guide.camera when a matrix has no rotation
 * (a zero or degenerate column). */
int lb_guide_conv_for(const lb_spec *spec, int map, int float_samples,
		      lb_guide_conv *cv, lb_error *err);

/* What the decoded normals of a map suggest about its conventions. */
#define LB_GUIDE_Y_INWARD 1u	/* at the silhouette n.y points inward: y down */
#define LB_GUIDE_Z_AWAY 2u	/* most normals face away: world space or z away */
#define LB_GUIDE_WARNING_MAX 256

/* Look at a decoded map as a renderer's normal pass should look: at the
 * silhouette (fully covered pixels next to ones that are not, ignoring an
 * antialiased fringe and the image's edges) n.xy points outward from the
 * figure, and covered normals face
 * the viewer (n.z >= 0). A set of LB_GUIDE_* for what does not hold, with
 * enough pixels to tell; 0 for a map that looks right or too small. */
unsigned lb_guide_conventions(const lb_guide *g);

/* The warning for `flags` of spec's map (which key to change), in buf;
 * returns the number of warnings written, one per line, at most 2. */
int lb_guide_warning(unsigned flags, const lb_spec *spec, char *buf,
		     size_t size);

/* A position pass fits its normal map: the same size, and the same
 * foreground (its alpha > 0 when it has a fourth channel, else a position
 * that is not exactly 0) but for at most 1 % of the figure's pixels
 * (antialiased edges). 0, or -1 with an LB_EINVAL error on
 * guide.position naming what differs. */
int lb_guide_check_position(const lb_guide *g, const lb_image *pos,
			    lb_error *err);

/* Check a position pass against g (lb_guide_check_position) and give g
 * its positions: on every foreground pixel the pass's value, divided by
 * its coverage where the pass has a fourth channel below 1 (a renderer
 * filters data passes against an empty background: a silhouette pixel's
 * position is pulled toward the origin), or, where the pass does not cover
 * the pixel, the position of the foreground pixel before it. 0, or -1
 * with `err`. */
int lb_guide_set_position(lb_guide *g, const lb_image *pos, lb_error *err);

/* The bounding box of g's foreground positions: min x, y, z, max x, y, z.
 * g->pos must be set. */
void lb_guide_position_box(const lb_guide *g, float box[6]);

/* Decode a normal-map image (3 or 4 channels, values in [0,1]): n = 2v - 1,
 * y negated when `flip_y`, renormalised. Foreground is alpha > 0 when the
 * image has alpha, otherwise any pixel that is not exactly black; pixels
 * whose vector has zero length are background too. NULL with `err` on
 * failure; free with lb_guide_free. */
lb_guide *lb_guide_from_image(const lb_image *img, int flip_y, lb_error *err);

/* lb_guide_from_image one row at a time, for decoders that never hold the
 * whole image: 0 if c (samples per pixel) can be a normal map, else -1
 * with an error naming it; then put every row y of c-sample pixels (c is 3,
 * or 4 with alpha in [0,1]) into a guide from lb_guide_new (set has_alpha
 * = c == 4) converted by `cv` (NULL: the zero conversion), and finish with
 * lb_guide_index. */
int lb_guide_check_channels(int c, lb_error *err);
void lb_guide_put_row(lb_guide *g, int y, const float *row, int c,
		      const lb_guide_conv *cv);

/* The sphere guide of a w x h exemplar: pixel (x, y) inside the inscribed
 * disc has n = ((x+.5)/w*2-1, 1-(y+.5)/h*2, sqrt(1-nx^2-ny^2)); outside it is
 * background. NULL with `err` on failure. */
lb_guide *lb_guide_sphere(int w, int h, lb_error *err);

/* Allocate an empty (all background) guide. */
lb_guide *lb_guide_new(int w, int h, lb_error *err);

/* Rebuild fg/nfg from alpha (> 0 is foreground). */
void lb_guide_index(lb_guide *g);

/* Frees everything; NULL is a no-op. */
void lb_guide_free(lb_guide *g);

#endif
