/* Where each normal is painted: the lookup that takes the place of the
 * lit-sphere map L(n) when the exemplar comes with a normal map of its
 * own (the job's exemplar_normals), built once per plan.
 *
 * The normals live on a G x G grid over the lit sphere's disc: normal n
 * is in the cell that L(n) (litsphere.h, back-facing normals at the rim
 * by lb_front_scale) gives on a G x G exemplar. Every cell holds the
 * exemplar pixel painted with a normal in it, the one deepest inside the
 * painted area (a chamfer distance to its edge), ties to the lowest
 * pixel index; a cell no painted normal falls in takes the pixel of the
 * nearest cell that has one (a breadth-first fill in index order). So
 * place(n) is O(1) and the whole build is deterministic. Each cell also
 * lists all its painted pixels, for place(n) near a given point. */
#ifndef LB_EXMAP_H
#define LB_EXMAP_H

#include <stddef.h>
#include <stdint.h>

#include "cancel.h"
#include "error.h"
#include "guide.h"
#include "image.h"
#include "litsphere.h"

/* The grid's side for a w x h exemplar: max(w, h) within 16..512, so that
 * a sphere exemplar of up to 512 pixels has one cell per pixel. */
int lb_exmap_side(int w, int h);

typedef struct lb_exmap {
	int w, h;		/* the exemplar's (and its normal map's) size */
	int G;			/* the grid's side */
	uint8_t *mask;		/* w * h: 1 on the painted area */
	uint32_t npainted;	/* pixels in the mask */
	uint32_t *place;	/* G * G: the exemplar pixel (raster index) of
				 * each cell, filled */
	uint32_t *from;		/* G * G: the filled cell each cell's place
				 * comes from (itself when filled) */
	uint32_t *cell_start;	/* G * G + 1: cell c's painted pixels are
				 * cell_xy[cell_start[c] .. cell_start[c + 1]) */
	uint16_t *cell_xy;	/* npainted x 2: their columns and rows, in
				 * raster order within a cell */
	int Gc;			/* the coarse grid's side: G / LB_EXMAP_COARSE */
	float reach;		/* LB_EXMAP_REACH in pixels */
	uint32_t *coarse_start;	/* Gc * Gc + 1: as cell_start, coarse */
	uint16_t *coarse_xy;	/* npainted x 2: as cell_xy, coarse, each
				 * cell's by tile of LB_EXMAP_TILE pixels (the
				 * tiles in raster order), raster order in one */
	int tw;			/* tiles a row */
	uint32_t *run_start;	/* Gc * Gc + 1: coarse cell c's runs (its
				 * pixels of one tile) are run[run_start[c] ..
				 * run_start[c + 1]) */
	uint32_t *run;		/* x 2: each run's tile (row << 16 | column)
				 * and first entry of coarse_xy; it ends
				 * where the next (or the cell's list) starts */
	uint8_t *shown;		/* G * G: 1 when a painted pixel's normal is
				 * in the cell or one of its 8 neighbours */
	uint32_t *nearest;	/* w * h: the nearest painted pixel (itself on
				 * the mask), lb_nearest_set */
	uint32_t *cell_of;	/* w * h: the cell of each painted pixel's
				 * normal (undefined off the mask) */
} lb_exmap;

/* Build the lookup of exemplar normal map exn. The painted area is exn's
 * pixels with coverage >= 0.5, less those that `exemplar` (NULL: none; a
 * 2- or 4-channel image of exn's size) leaves transparent; if that is
 * empty, every foreground pixel of exn. NULL with `err`: an LB_EINVAL on
 * exemplar_normals when exn shows no normal there, or no memory. */
lb_exmap *lb_exmap_new(const lb_guide *exn, const lb_image *exemplar,
		       lb_error *err);

void lb_exmap_free(lb_exmap *m);

/* The most a w x h exemplar's lookup holds once trimmed (lb_exmap_trim),
 * every pixel painted: for a cache's count. */
size_t lb_exmap_bytes(int w, int h);

/* Free what only the plan's preparation reads (mask, nearest, cell_of:
 * lb_exmap_sphere, lb_exmap_disc and lb_exmap_extend need them), keeping
 * what place(n), place(n) near and the coverage read. */
void lb_exmap_trim(lb_exmap *m);

/* The cell of normal n (unit, or (0,0,0)). */
static inline __attribute__((always_inline)) uint32_t
lb_exmap_cell(const lb_exmap *m, const float *n)
{
	float u, v;

	lb_litsphere_uv(n, m->G, m->G, &u, &v);
	return (uint32_t)lb_pixel_index(v, m->G) * (uint32_t)m->G +
	       (uint32_t)lb_pixel_index(u, m->G);
}

/* Scale n's offset inside its cell (gu, gv: its lit-sphere coordinates
 * on the G x G grid, ix, iy its cell) to pixels as on the sphere (w / G,
 * h / G: under half a pixel) and add it to pixel q. */
static inline __attribute__((always_inline)) void
lb_exmap_subcell(const lb_exmap *m, uint32_t q, float gu, float gv, int ix,
		 int iy, float *u, float *v)
{
	gu = gu - (float)ix;
	gv = gv - (float)iy;
	/* NaN and the clamped edges: the pixel's centre */
	gu = gu >= 0.0f && gu <= 1.0f ? gu : 0.5f;
	gv = gv >= 0.0f && gv <= 1.0f ? gv : 0.5f;
	*u = (float)(q % (uint32_t)m->w) + gu * ((float)m->w / (float)m->G);
	*v = (float)(q / (uint32_t)m->w) + gv * ((float)m->h / (float)m->G);
}

/* place(n): where the exemplar paints the normal nearest n, in exemplar
 * pixel coordinates (as lb_litsphere_uv's): the painted pixel of n's
 * cell (the deepest), plus n's offset inside its cell scaled to pixels
 * as on the sphere (lb_exmap_subcell), so that on a sphere exemplar of up
 * to 512 pixels place(n) is L(n) exactly. */
static inline __attribute__((always_inline)) void
lb_exmap_place(const lb_exmap *m, const float *n, float *u, float *v)
{
	float gu, gv;
	int ix, iy;

	lb_litsphere_uv(n, m->G, m->G, &gu, &gv);
	ix = lb_pixel_index(gu, m->G);
	iy = lb_pixel_index(gv, m->G);
	lb_exmap_subcell(m, m->place[(uint32_t)iy * (uint32_t)m->G + (uint32_t)ix],
			 gu, gv, ix, iy, u, v);
}

/* place(n) near (hx, hy) (exemplar pixel coordinates): of the painted
 * pixels of n's cell, the one nearest (hx, hy), ties to the lowest index,
 * found from hy's row outward (the cell's pixels are in raster order)
 * among at most LB_EXMAP_NEAR_MAX of them; for a cell no painted normal
 * falls in, the nearest of the pixels of the nearest ring of cells
 * around it (rings 1 .. LB_EXMAP_NEAR_CELLS) that has any, else of the
 * filled cell its place comes from.
 * A figure painted on several parts with the same normals (two arms)
 * keeps each part's painting where the target's cluster is: a painted
 * keyframe reads its own strokes back on the next frames.
 * The reach: when that pixel is farther than LB_EXMAP_REACH x the
 * exemplar's side from (hx, hy), the nearest painted pixel whose normal
 * is in n's coarse cell (LB_EXMAP_COARSE x LB_EXMAP_COARSE cells: a few
 * degrees; if none, the 8 around it) takes its place when it is nearer
 * by more than the reach. A small part shows few of the fine cells'
 * normals (each is a fifth of a degree), so without it a head turned by
 * a few degrees reads the chest's strokes, which show the head's new
 * normals exactly; a lit sphere shows each normal once, within a coarse
 * cell of side under the reach, so there nothing changes. */
#define LB_EXMAP_NEAR_MAX 256
#define LB_EXMAP_NEAR_CELLS 2
#define LB_EXMAP_COARSE 8
#define LB_EXMAP_REACH 0.04
#define LB_EXMAP_TILE 16
void lb_exmap_place_near(const lb_exmap *m, const float *n, float hx,
			 float hy, float *u, float *v);

/* place(n) near h for `count` normals n (3 floats each) and points h (2
 * each) into uv (2 each): lb_exmap_place_near's answers, faster than one
 * call each for many normals at once. */
void lb_exmap_place_near_n(const lb_exmap *m, size_t count, const float *n,
			   const float *h, float *uv);

/* 1 when the painting shows normal n (its cell or a neighbour holds a
 * painted pixel). */
static inline int
lb_exmap_shows(const lb_exmap *m, const float *n)
{
	return m->shown[lb_exmap_cell(m, n)];
}

/* The fraction of g's foreground pixels whose normal the painting shows
 * (1 for a guide without foreground). */
double lb_exmap_coverage(const lb_exmap *m, const lb_guide *g);

/* The virtual lit sphere of layer `img` (3 channels, the exemplar's
 * size): its colours on the painted area averaged per cell of the grid,
 * the empty cells on the disc filled smoothly by push-pull and those off
 * it (which only the blur and the rim read) from their nearest filled
 * cell, as the sphere path's rim fill does; the grid then blurred by the
 * separation's blur at `sigma` (a fraction of the grid's side, as of the
 * exemplar's width on the sphere: 0 none), and read back, bilinear, at
 * the normal of every pixel of a w x h lit sphere (pixels outside the disc
 * at the rim's), so that L(n) on the result is the painting's colour of
 * n, the base of normal n when sigma is the job's. The base is a
 * function of the normal blurred among normals, not across the picture:
 * a keyframe's base is not muddied by its neighbouring parts. NULL with
 * `err`. */
lb_image *lb_exmap_sphere(const lb_exmap *m, const lb_image *img,
			  double sigma, const lb_cancel *stop, lb_error *err);

/* 1 when the painted area is a disc (a lit sphere, a matcap): the disc
 * fitted to it as lb_separated fits the painted disc to the alpha (the
 * centroid, and the radius of a disc of its area less half a pixel) in
 * `disc`, when no more than 0.5 % of its pixels lie more than a pixel off
 * that disc's edge (painted outside it, or unpainted inside); else 0.
 * The plan then keeps today's in-disc rule (lb_disc_reflect) with that
 * disc, so that a sphere exemplar with its own sphere normals renders as
 * the sphere path does. */
int lb_exmap_disc(const lb_exmap *m, float disc[3]);

/* The in-disc rule for any other painted shape: fill each layer (3 channels,
 * the exemplar's size) outside the painted area with its value at the
 * reflection 2 f(p) - p of the pixel through its nearest painted pixel
 * f(p) when that lands in the painted area, else at f(p); all layers
 * from the same pixels. */
void lb_exmap_extend(const lb_exmap *m, lb_image *const *layers,
		     int nlayers);

#endif
