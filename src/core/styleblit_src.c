/* lb_styleblit_src: the exemplar packed for the styleblit passes, once per
 * exemplar (styleblit_src.h says what is kept and why). The two special
 * cases are found by checking every pixel against what the fast path
 * would read, so whichever path a frame takes it reads the same floats. */
#include "styleblit_src.h"
#include "styleblit_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* lb_guide_sphere's normal in double, as it computes it. */
static double
sphere_nx(int x, int w)
{
	return (x + 0.5) / w * 2.0 - 1.0;
}

static double
sphere_ny(int y, int h)
{
	return 1.0 - (y + 0.5) / h * 2.0;
}

/* The source guide's normal at pixel i as the acceptance test compares
 * it: -1s off the foreground. */
static void
guide_normal(const lb_guide *src, size_t i, float *n)
{
	const int in = src->alpha[i] > 0.0f;

	for (int k = 0; k < 3; k++)
		n[k] = in ? src->n[i * 3 + k] : -1.0f;
}

/* Make the sphere's terms and keep them (sp->sphere = 1) if src is, bit
 * for bit, what sb_src_normal computes from them. 0, or -1 on no
 * memory. */
static int
find_sphere(lb_styleblit_src *sp, const lb_guide *src, lb_error *err)
{
	const int w = sp->w, h = sp->h;

	sp->fx = malloc(sizeof(float) * (size_t)w);
	sp->dx2 = malloc(sizeof(double) * (size_t)w);
	sp->fy = malloc(sizeof(float) * (size_t)h);
	sp->dy2 = malloc(sizeof(double) * (size_t)h);
	if (sp->fx == NULL || sp->dx2 == NULL || sp->fy == NULL ||
	    sp->dy2 == NULL)
		return lb_error_nomem(err, "styleblit source");
	for (int x = 0; x < w; x++) {
		const double nx = sphere_nx(x, w);

		sp->fx[x] = (float)nx;
		sp->dx2[x] = nx * nx;
	}
	for (int y = 0; y < h; y++) {
		const double ny = sphere_ny(y, h);

		sp->fy[y] = (float)ny;
		sp->dy2[y] = ny * ny;
	}
	sp->sphere = 1;
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			float a[3], b[3];

			sb_src_normal(sp, x, y, a);
			guide_normal(src, (size_t)y * w + x, b);
			if (memcmp(a, b, sizeof a) != 0) {
				sp->sphere = 0;
				return 0;
			}
		}
	return 0;
}

/* The k of an 8-bit sample's float v = k / 255.0f (the PNG decoder's),
 * or -1 when v is no such float. */
static int
eight_bit(const float *lut8, float v)
{
	int k;

	if (!(v >= 0.0f && v <= 1.0f))
		return -1;
	k = (int)lrintf(v * 255.0f);
	return memcmp(&lut8[k], &v, sizeof v) == 0 ? k : -1;
}

/* Keep the colours as 8-bit codes (sp->c8) if every sample of s is some
 * lut8[k]. 0, or -1 on no memory. */
static int
find_eight_bit(lb_styleblit_src *sp, const lb_image *s, lb_error *err)
{
	const size_t npx = (size_t)s->w * s->h;

	for (int k = 0; k < 256; k++)
		sp->lut8[k] = (float)k / 255.0f;
	for (size_t i = 0; i < npx * 3; i++)
		if (eight_bit(sp->lut8, s->px[i]) < 0)
			return 0;
	if ((sp->c8 = malloc(sizeof(uint32_t) * npx)) == NULL)
		return lb_error_nomem(err, "styleblit source");
	for (size_t i = 0; i < npx; i++)
		sp->c8[i] = (uint32_t)eight_bit(sp->lut8, s->px[i * 3 + 0]) |
			    (uint32_t)eight_bit(sp->lut8, s->px[i * 3 + 1]) << 8 |
			    (uint32_t)eight_bit(sp->lut8, s->px[i * 3 + 2]) << 16;
	return 0;
}

/* A w x h table of 16-byte cells, or NULL with `err`. */
static sb_px4 *
px4_table(size_t npx, lb_error *err)
{
	size_t bytes;
	sb_px4 *t;

	if (lb_size_mul(npx, 1, sizeof(sb_px4), LB_IMAGE_MAX_BYTES, &bytes,
			err) < 0)
		return NULL;
	if ((t = aligned_alloc(16, bytes)) == NULL)
		lb_error_nomem(err, "styleblit source");
	return t;
}

int
lb_styleblit_check_source(const lb_image *s, const lb_guide *src, lb_error *err)
{
	if (s->c != 3)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "styleblit: the exemplar must have 3 channels, it has %d",
				    s->c);
	if (s->w != src->w || s->h != src->h || s->w <= 0 || s->h <= 0)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "styleblit: exemplar %dx%d and source guide %dx%d differ in size",
				    s->w, s->h, src->w, src->h);
	return 0;
}

lb_styleblit_src *
lb_styleblit_src_new(const lb_image *s, const lb_guide *src, lb_error *err)
{
	return lb_styleblit_src_new_paths(s, src, LB_SB_SPHERE | LB_SB_EIGHT,
					  err);
}

lb_styleblit_src *
lb_styleblit_src_new_paths(const lb_image *s, const lb_guide *src, int allow,
			   lb_error *err)
{
	lb_styleblit_src *sp;
	size_t npx;

	if (s == NULL || src == NULL) {
		lb_error_set(err, LB_EINVAL, NULL,
			     "styleblit: a required argument is NULL");
		return NULL;
	}
	if (lb_styleblit_check_source(s, src, err) < 0)
		return NULL;
	if ((sp = calloc(1, sizeof *sp)) == NULL) {
		lb_error_nomem(err, "styleblit source");
		return NULL;
	}
	sp->w = s->w;
	sp->h = s->h;
	npx = (size_t)s->w * s->h;
	if (find_sphere(sp, src, err) < 0 || find_eight_bit(sp, s, err) < 0)
		goto fail;
	if (!(allow & LB_SB_SPHERE))
		sp->sphere = 0;
	if (!(allow & LB_SB_EIGHT)) {
		free(sp->c8);
		sp->c8 = NULL;
	}
	if (!sp->sphere) {
		if ((sp->g = px4_table(npx, err)) == NULL)
			goto fail;
		for (size_t i = 0; i < npx; i++) {
			guide_normal(src, i, sp->g[i].v);
			sp->g[i].v[3] = 0.0f;
		}
	}
	if (sp->c8 == NULL) {
		if ((sp->c = px4_table(npx, err)) == NULL)
			goto fail;
		for (size_t i = 0; i < npx; i++) {
			memcpy(sp->c[i].v, s->px + i * 3, 3 * sizeof(float));
			sp->c[i].v[3] = 0.0f;
		}
	}
	return sp;
fail:
	lb_styleblit_src_free(sp);
	return NULL;
}

int
lb_styleblit_src_paths(const lb_styleblit_src *sp)
{
	return (sp->sphere ? LB_SB_SPHERE : 0) | (sp->c8 != NULL ? LB_SB_EIGHT : 0);
}

void
lb_styleblit_src_free(lb_styleblit_src *sp)
{
	if (sp == NULL)
		return;
	free(sp->fx);
	free(sp->fy);
	free(sp->dx2);
	free(sp->dy2);
	free(sp->g);
	free(sp->c8);
	free(sp->c);
	free(sp);
}
