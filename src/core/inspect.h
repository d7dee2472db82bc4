/* What is wrong with a job's inputs, from their decoded pixels: a normal
 * map whose vectors are not unit length where it is covered (a photograph,
 * an exemplar given as the map), a premultiplied map's fringe, an exemplar
 * that is no lit sphere (not square, its painted area no disc) or that
 * looks like a normal map. Pure functions; the callers turn the findings
 * into the job's warnings (the CLI on stderr, the daemon in the status
 * document's "warnings").
 *
 * The thresholds were chosen from real inputs (measured with this code's
 * definitions; doc/api.md, "What litblit checks in the inputs", has the
 * figures): Blender normal passes and the built-in sample have 0 to 0.5 %
 * of their covered pixels off unit length by more than 0.1, painted lit
 * spheres 78 to 97 %, noise about 90 %; painted spheres have 3 to 22 % of
 * their disc's pixels at unit length when read as normals, normal maps 98
 * to 100 %; painted spheres paint 98 % of the inscribed disc and none of
 * the corners outside it. */
#ifndef LB_INSPECT_H
#define LB_INSPECT_H

#include <stddef.h>

#include "guide.h"
#include "image.h"

/* A map is "not normals" when more than this share of its covered pixels
 * is off unit length by more than LB_GUIDE_UNIT_TOL (and it has at least
 * LB_INSPECT_MIN_PIXELS covered). */
#define LB_INSPECT_OFF_UNIT_SHARE 0.2
/* An exemplar "looks like a normal map" when more than this share of the
 * painted pixels of its disc decode (2v - 1) to unit vectors within
 * LB_GUIDE_UNIT_TOL. */
#define LB_INSPECT_EX_UNIT_SHARE 0.6
/* An exemplar's painted area is the inscribed disc when at least this
 * share of the disc is painted and at most LB_INSPECT_DISC_OUT of the
 * pixels outside it. */
#define LB_INSPECT_DISC_IN 0.9
#define LB_INSPECT_DISC_OUT 0.1
/* Fewer pixels than this: too few to tell, no finding. */
#define LB_INSPECT_MIN_PIXELS 64
/* Premultiplied is told from at least this many fringe pixels. */
#define LB_INSPECT_MIN_FRINGE 32

/* 1 when the map's fringe (stats: pixels with alpha in [0.35, 0.85]) is
 * premultiplied: its samples divided by alpha decode to unit vectors for
 * at least half of it and for at least twice as many pixels as the samples
 * as they are; 0 otherwise, or with fewer than LB_INSPECT_MIN_FRINGE
 * fringe pixels. (A straight fringe decodes to unit vectors as it is; a
 * premultiplied one decodes to vectors of length about alpha.) */
int lb_inspect_alpha(const lb_guide_stats *stats);

/* The share of a map's covered pixels off unit length (0 when it has
 * fewer than LB_INSPECT_MIN_PIXELS). */
double lb_inspect_off_unit(const lb_guide *g);

/* What an exemplar looks like. */
typedef struct lb_inspect_exemplar_info {
	int w, h;
	int by_alpha;		/* painted = alpha > 0.5; else = differs from
				 * the corners' colour by more than 0.1 */
	double disc_painted;	/* share of the inscribed disc painted */
	double out_painted;	/* share of the pixels outside it painted (0
				 * when there are none) */
	double unit_share;	/* share of the disc's painted pixels whose
				 * colour decodes to a unit normal */
} lb_inspect_exemplar_info;

void lb_inspect_exemplar(const lb_image *ex, lb_inspect_exemplar_info *out);

/* The warnings about a map (decoded into g), one per line into buf (size
 * bytes, always terminated), none when it looks like normals; returns how
 * many. Each says what was found and what was expected. */
int lb_inspect_map_warnings(const lb_guide *g, char *buf, size_t size);

/* The same for an exemplar: not square, its painted area not a disc, it
 * looks like a normal map. */
int lb_inspect_exemplar_warnings(const lb_image *ex, char *buf, size_t size);

#define LB_INSPECT_WARNINGS_MAX 1024

#endif
