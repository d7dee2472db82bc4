/* Smaller copies of an exemplar and of a normal map, by area: each output
 * pixel is the coverage-weighted mean of the input pixels under it (a box
 * filter exact to the fraction of a pixel). For previews that look like
 * the full render made smaller. */
#ifndef LB_SHRINK_H
#define LB_SHRINK_H

#include "error.h"
#include "guide.h"
#include "image.h"

/* img at w x h (at most its own size; 1..4 channels). With alpha (2 or 4
 * channels) the colour is averaged weighted by it, so a transparent
 * pixel's colour does not bleed in. NULL with err. */
lb_image *lb_image_shrink(const lb_image *img, int w, int h, lb_error *err);

/* g at w x h (at most its own size): normals averaged weighted by coverage
 * and renormalised, coverage averaged, the position pass (if any) averaged
 * like the normals; the foreground is where the coverage is > 0. NULL with
 * err. */
lb_guide *lb_guide_shrink(const lb_guide *g, int w, int h, lb_error *err);

/* The size of a w x h image whose longer side is at most `side`, the
 * aspect kept (each side at least 1): *ow x *oh; w x h when it is within. */
void lb_shrink_fit(int w, int h, int side, int *ow, int *oh);

#endif
