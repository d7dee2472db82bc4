/* Area shrinking of images and normal maps (shrink.h). */
#include "shrink.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void
lb_shrink_fit(int w, int h, int side, int *ow, int *oh)
{
	int m = w > h ? w : h;

	if (side <= 0 || m <= side) {
		*ow = w;
		*oh = h;
		return;
	}
	*ow = (int)lround((double)w * side / m);
	*oh = (int)lround((double)h * side / m);
	if (*ow < 1)
		*ow = 1;
	if (*oh < 1)
		*oh = 1;
}

/* The input pixels under output pixel i of n over `size` input pixels:
 * from *a to *b (exclusive), with the weights of the first and the last
 * (partial pixels). */
typedef struct span {
	int a, b;
	float wa, wb;
} span;

static span *
spans(int size, int n, lb_error *err)
{
	span *s = malloc(sizeof *s * (size_t)n);
	double step = (double)size / n;

	if (s == NULL) {
		lb_error_nomem(err, "shrink");
		return NULL;
	}
	for (int i = 0; i < n; i++) {
		double x0 = i * step, x1 = (i + 1) * step;
		int a = (int)floor(x0), b = (int)ceil(x1);

		if (b > size)
			b = size;
		if (b <= a)
			b = a + 1;
		s[i].a = a;
		s[i].b = b;
		s[i].wa = (float)((a + 1 < x1 ? a + 1 : x1) - x0);
		s[i].wb = b - a > 1 ? (float)(x1 - (b - 1)) : s[i].wa;
	}
	return s;
}

static inline float
weight(const span *s, int k)
{
	return k == s->a ? s->wa : k == s->b - 1 ? s->wb : 1.0f;
}

static int
check_size(int sw, int sh, int w, int h, lb_error *err)
{
	if (w < 1 || h < 1 || w > sw || h > sh)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "cannot shrink %dx%d to %dx%d", sw, sh, w, h);
	return 0;
}

lb_image *
lb_image_shrink(const lb_image *img, int w, int h, lb_error *err)
{
	span *sx = NULL, *sy = NULL;
	lb_image *out;
	int c = img->c, ac = (c == 2 || c == 4) ? c - 1 : -1;

	if (check_size(img->w, img->h, w, h, err) < 0 ||
	    (out = lb_image_new(w, h, c, err)) == NULL)
		return NULL;
	if ((sx = spans(img->w, w, err)) == NULL ||
	    (sy = spans(img->h, h, err)) == NULL) {
		free(sx);
		lb_image_free(out);
		return NULL;
	}
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			double acc[4] = { 0, 0, 0, 0 }, wsum = 0, asum = 0;
			float *o = out->px + ((size_t)y * w + x) * (size_t)c;

			for (int v = sy[y].a; v < sy[y].b; v++)
				for (int u = sx[x].a; u < sx[x].b; u++) {
					const float *p = img->px +
						((size_t)v * img->w + u) * (size_t)c;
					double wt = (double)weight(&sy[y], v) *
						    weight(&sx[x], u);
					double cw = ac >= 0 ? wt * p[ac] : wt;

					for (int k = 0; k < c; k++)
						if (k != ac)
							acc[k] += cw * p[k];
					if (ac >= 0)
						asum += wt * p[ac];
					wsum += wt;
				}
			for (int k = 0; k < c; k++)
				if (k == ac)
					o[k] = (float)(asum / wsum);
				else
					o[k] = ac < 0 ? (float)(acc[k] / wsum) :
					       asum > 0 ? (float)(acc[k] / asum) : 0.0f;
		}
	free(sx);
	free(sy);
	return out;
}

lb_guide *
lb_guide_shrink(const lb_guide *g, int w, int h, lb_error *err)
{
	span *sx = NULL, *sy = NULL;
	lb_guide *out;

	if (check_size(g->w, g->h, w, h, err) < 0 ||
	    (out = lb_guide_new(w, h, err)) == NULL)
		return NULL;
	out->has_alpha = g->has_alpha;
	if (g->pos != NULL &&
	    (out->pos = calloc((size_t)w * h * 3, sizeof(float))) == NULL) {
		lb_error_nomem(err, "shrunk position pass");
		goto fail;
	}
	if ((sx = spans(g->w, w, err)) == NULL ||
	    (sy = spans(g->h, h, err)) == NULL)
		goto fail;
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			double n[3] = { 0, 0, 0 }, q[3] = { 0, 0, 0 };
			double asum = 0, wsum = 0, len;
			size_t o = (size_t)y * w + x;

			for (int v = sy[y].a; v < sy[y].b; v++)
				for (int u = sx[x].a; u < sx[x].b; u++) {
					size_t i = (size_t)v * g->w + u;
					double wt = (double)weight(&sy[y], v) *
						    weight(&sx[x], u);
					double cw = wt * g->alpha[i];

					for (int k = 0; k < 3; k++) {
						n[k] += cw * g->n[i * 3 + k];
						if (g->pos != NULL)
							q[k] += cw * g->pos[i * 3 + k];
					}
					asum += cw;
					wsum += wt;
				}
			len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
			if (asum <= 0 || !(len > 1e-6))
				continue;	/* background */
			out->alpha[o] = (float)(asum / wsum);
			for (int k = 0; k < 3; k++) {
				out->n[o * 3 + k] = (float)(n[k] / len);
				if (out->pos != NULL)
					out->pos[o * 3 + k] = (float)(q[k] / asum);
			}
		}
	free(sx);
	free(sy);
	lb_guide_index(out);
	return out;
fail:
	free(sx);
	free(sy);
	lb_guide_free(out);
	return NULL;
}
