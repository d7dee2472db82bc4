/* Exemplar preparation: fill the transparent rim from the nearest painted
 * pixel, then split into a Gaussian base and a signed detail layer. */
#include "separate.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "blur.h"

/* The separation's blur at a large sigma (lb_gaussian_blur_cells_until):
 * above both of these it blurs a smaller copy; at or below either, every
 * pixel. */
#define COARSE_MIN_SIGMA 0.1		/* of the exemplar's width */
#define COARSE_MIN_SIGMA_PX 32.0
/* the blur on cells takes about an exact blur's time of this radius,
 * whatever sigma is (measured: a 2048^2 exemplar, sigma 0.11 to 1,
 * 0.03-0.05 s over sigma 0's; sigma 0.1, radius 615, exact: 1.8 s) */
#define COARSE_EQUIV_RADIUS 10.0

/* The base's blur: on cells at a sigma above both COARSE_MIN_*, else
 * the exact one, so that the default sigma (0.03) blurs as it always
 * has, bit for bit. */
int
lb_separation_blur(lb_image *base, double sigma, const lb_cancel *stop,
		   lb_error *err)
{
	double sigma_px = sigma * base->w;

	if (sigma > COARSE_MIN_SIGMA && sigma_px > COARSE_MIN_SIGMA_PX)
		return lb_gaussian_blur_cells_until(base, sigma_px, stop, err);
	return lb_gaussian_blur_until(base, sigma_px, stop, err);
}

double
lb_separated_blur_radius(int width, double sigma)
{
	double sigma_px = sigma * width;

	if (sigma_px <= 0.0)
		return 0.0;
	if (sigma > COARSE_MIN_SIGMA && sigma_px > COARSE_MIN_SIGMA_PX)
		return COARSE_EQUIV_RADIUS;
	return fmin(ceil(3.0 * sigma_px), (double)LB_IMAGE_MAX_SIDE);
}

#define EDT_INF 1e20

/* Felzenszwalb-Huttenlocher 1-D squared distance transform of f (length n)
 * with the argmin: d[q] = min_p (q - p)^2 + f[p], arg[q] = that p. */
static void
edt_1d(const double *f, int n, double *d, int *arg, int *v, double *z)
{
	int k = 0;

	v[0] = 0;
	z[0] = -EDT_INF;
	z[1] = EDT_INF;
	for (int q = 1; q < n; q++) {
		double s;

		for (;;) {
			int p = v[k];

			s = ((f[q] + (double)q * q) - (f[p] + (double)p * p)) /
			    (2.0 * q - 2.0 * p);
			if (s > z[k])
				break;
			k--;	/* stops at k = 0, where z[0] = -inf */
		}
		k++;
		v[k] = q;
		z[k] = s;
		z[k + 1] = EDT_INF;
	}
	k = 0;
	for (int q = 0; q < n; q++) {
		while (z[k + 1] < q)
			k++;
		d[q] = (double)(q - v[k]) * (q - v[k]) + f[v[k]];
		arg[q] = v[k];
	}
}

int
lb_nearest_set(const uint8_t *set, int w, int h, uint32_t *nearest,
	       const lb_cancel *stop, lb_error *err)
{
	int n = w > h ? w : h;
	double *col = malloc(sizeof(double) * (size_t)w * h);
	int *rowof = malloc(sizeof(int) * (size_t)w * h);
	double *d = malloc(sizeof(double) * n);
	double *z = malloc(sizeof(double) * (n + 1));
	int *arg = malloc(sizeof(int) * n), *v = malloc(sizeof(int) * n);
	int ret = -1, any = 0;

	if (!col || !rowof || !d || !z || !arg || !v) {
		lb_error_nomem(err, "rim fill");
		goto out;
	}
	/* columns: the nearest set pixel in the same column (ties to the
	 * upper one, as the 1-D transform breaks them), in two sweeps over
	 * the rows: above, then below */
	{
		int *last = malloc(sizeof(int) * (size_t)w);

		if (last == NULL) {
			lb_error_nomem(err, "rim fill");
			goto out;
		}
		for (int x = 0; x < w; x++)
			last[x] = -1;
		for (int y = 0; y < h; y++) {
			const uint8_t *sr = set + (size_t)y * w;
			int *above = rowof + (size_t)y * w;

			for (int x = 0; x < w; x++) {
				if (sr[x]) {
					last[x] = y;
					any = 1;
				}
				above[x] = last[x];
			}
		}
		for (int x = 0; x < w; x++)
			last[x] = -1;
		for (int y = h - 1; y >= 0; y--) {
			const uint8_t *sr = set + (size_t)y * w;
			int *r = rowof + (size_t)y * w;
			double *c = col + (size_t)y * w;

			if (lb_cancel_check(stop, err) < 0) {
				free(last);
				goto out;
			}
			for (int x = 0; x < w; x++) {
				int a = r[x], b;

				if (sr[x])
					last[x] = y;
				b = last[x];
				if (a < 0 || (b >= 0 && b - y < y - a))
					a = b;
				r[x] = a < 0 ? y : a;
				c[x] = a < 0 ? EDT_INF : (double)(y - a) * (y - a);
			}
		}
		free(last);
	}
	if (!any) {
		ret = 1;
		goto out;
	}
	/* rows: combine the column distances */
	for (int y = 0; y < h; y++) {
		if (lb_cancel_check(stop, err) < 0)
			goto out;
		edt_1d(col + (size_t)y * w, w, d, arg, v, z);
		for (int x = 0; x < w; x++) {
			int sx = arg[x];
			int sy = rowof[(size_t)y * w + sx];

			nearest[(size_t)y * w + x] = (uint32_t)sy * w + sx;
		}
	}
	ret = 0;
out:
	free(col);
	free(rowof);
	free(d);
	free(z);
	free(arg);
	free(v);
	return ret;
}

/* For every pixel, the raster index of the nearest pixel with alpha > 0
 * (itself when opaque). Returns 0, or -1 (no opaque pixel, no memory, or
 * `stop`, polled once a column and once a row). */
static int
nearest_opaque(const lb_image *img, uint32_t *nearest, const lb_cancel *stop,
	       lb_error *err)
{
	size_t npx = (size_t)img->w * img->h;
	uint8_t *set = malloc(npx);
	int rc;

	if (set == NULL)
		return lb_error_nomem(err, "rim fill");
	for (size_t i = 0; i < npx; i++)
		set[i] = img->px[i * img->c + img->c - 1] > 0.0f;
	rc = lb_nearest_set(set, img->w, img->h, nearest, stop, err);
	free(set);
	if (rc == 1)
		return lb_error_set(err, LB_EINVAL, "exemplar",
				    "exemplar: the image is fully transparent (no pixel has alpha > 0)");
	return rc;
}

/* 3-channel copy of the exemplar's colour, gray replicated, rim filled. */
static lb_image *
exemplar_rgb(const lb_image *img, const lb_cancel *stop, lb_error *err)
{
	lb_image *s = lb_image_new(img->w, img->h, 3, err);
	size_t npx = (size_t)img->w * img->h;
	int c = img->c, has_alpha = c == 2 || c == 4;
	uint32_t *nearest = NULL;

	if (s == NULL)
		return NULL;
	if (has_alpha) {
		nearest = malloc(sizeof(uint32_t) * npx);
		if (nearest == NULL) {
			lb_error_nomem(err, "rim fill");
			goto fail;
		}
		if (nearest_opaque(img, nearest, stop, err) < 0)
			goto fail;
	}
	for (size_t i = 0; i < npx; i++) {
		const float *src = img->px + (nearest ? nearest[i] : i) * (size_t)c;

		if (c <= 2) {
			s->px[i * 3] = s->px[i * 3 + 1] = s->px[i * 3 + 2] = src[0];
		} else {
			s->px[i * 3] = src[0];
			s->px[i * 3 + 1] = src[1];
			s->px[i * 3 + 2] = src[2];
		}
	}
	free(nearest);
	return s;
fail:
	free(nearest);
	lb_image_free(s);
	return NULL;
}

/* The disc the alpha paints: see lb_separated.disc. */
static void
fit_disc(const lb_image *img, float disc[3])
{
	double sx = 0.0, sy = 0.0, n = 0.0;

	disc[0] = disc[1] = disc[2] = 0.0f;
	if (img->c != 2 && img->c != 4)
		return;
	for (int y = 0; y < img->h; y++)
		for (int x = 0; x < img->w; x++)
			if (img->px[((size_t)y * img->w + x) * img->c + img->c - 1] >= 0.5f) {
				sx += x + 0.5;
				sy += y + 0.5;
				n += 1.0;
			}
	if (n < 1.0 || n >= (double)img->w * img->h)
		return;
	disc[0] = (float)(sx / n);
	disc[1] = (float)(sy / n);
	disc[2] = (float)fmax(sqrt(n / M_PI) - 0.5, 0.5);
}

lb_separated *
lb_separated_new(const lb_image *img, double sigma, lb_error *err)
{
	return lb_separated_new_until(img, sigma, NULL, err);
}

lb_separated *
lb_separated_new_until(const lb_image *img, double sigma, const lb_cancel *stop,
		       lb_error *err)
{
	lb_separated *ex = calloc(1, sizeof *ex);
	size_t n;

	if (ex == NULL) {
		lb_error_nomem(err, "exemplar");
		return NULL;
	}
	ex->s = exemplar_rgb(img, stop, err);
	if (ex->s == NULL)
		goto fail;
	ex->base = lb_image_dup(ex->s, err);
	if (ex->base == NULL ||
	    lb_separation_blur(ex->base, sigma, stop, err) < 0)
		goto fail;
	ex->detail = lb_image_new(img->w, img->h, 3, err);
	if (ex->detail == NULL)
		goto fail;
	n = (size_t)img->w * img->h * 3;
	for (size_t i = 0; i < n; i++)
		ex->detail->px[i] = ex->s->px[i] - ex->base->px[i];
	fit_disc(img, ex->disc);
	return ex;
fail:
	lb_separated_free(ex);
	return NULL;
}

lb_separated *
lb_separated_new_masked_until(const lb_image *img, const uint32_t *nearest,
			      double sigma, const lb_cancel *stop, lb_error *err)
{
	lb_separated *ex = calloc(1, sizeof *ex);
	lb_image *rgb = NULL;
	size_t npx = (size_t)img->w * img->h;

	if (ex == NULL) {
		lb_error_nomem(err, "exemplar");
		return NULL;
	}
	if ((rgb = exemplar_rgb(img, stop, err)) == NULL ||
	    (ex->s = lb_image_new(img->w, img->h, 3, err)) == NULL)
		goto fail;
	/* the rim fill, from the painted area's nearest pixel */
	for (size_t i = 0; i < npx; i++)
		for (int c = 0; c < 3; c++)
			ex->s->px[i * 3 + c] = rgb->px[(size_t)nearest[i] * 3 + c];
	lb_image_free(rgb);
	rgb = NULL;
	if ((ex->base = lb_image_dup(ex->s, err)) == NULL ||
	    lb_separation_blur(ex->base, sigma, stop, err) < 0 ||
	    (ex->detail = lb_image_new(img->w, img->h, 3, err)) == NULL)
		goto fail;
	for (size_t i = 0; i < npx * 3; i++)
		ex->detail->px[i] = ex->s->px[i] - ex->base->px[i];
	return ex;
fail:
	lb_image_free(rgb);
	lb_separated_free(ex);
	return NULL;
}

void
lb_separated_free(lb_separated *ex)
{
	if (ex == NULL)
		return;
	lb_image_free(ex->s);
	lb_image_free(ex->base);
	lb_image_free(ex->detail);
	free(ex);
}
