/* Exemplar preparation: fill the transparent rim from the nearest painted
 * pixel, then split into a Gaussian base and a signed detail layer. */
#include "separate.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "simd.h"

float *
lb_gaussian_kernel(double sigma_px, int *radius, lb_error *err)
{
	int r = (int)ceil(3.0 * sigma_px);
	float *k;
	double sum = 0.0;

	if (r > LB_IMAGE_MAX_SIDE)
		r = LB_IMAGE_MAX_SIDE;
	k = malloc(sizeof(float) * (size_t)(2 * r + 1));
	if (k == NULL) {
		lb_error_nomem(err, "Gaussian kernel");
		return NULL;
	}
	double *tmp = malloc(sizeof(double) * (size_t)(2 * r + 1));
	if (tmp == NULL) {
		free(k);
		lb_error_nomem(err, "Gaussian kernel");
		return NULL;
	}
	for (int i = -r; i <= r; i++) {
		tmp[i + r] = exp(-(double)i * i / (2.0 * sigma_px * sigma_px));
		sum += tmp[i + r];
	}
	for (int i = 0; i < 2 * r + 1; i++)
		k[i] = (float)(tmp[i] / sum);
	free(tmp);
	*radius = r;
	return k;
}

/* One 1-D pass along rows (horizontal) of an interleaved image, clamp to
 * edge; `line` is scratch for one padded row, `acc` for one row. Tap by
 * tap over the whole row, so the inner loop is contiguous and vectorises;
 * the kernel is symmetric, so taps t and -t share one multiply. */
LB_SIMD_CLONES static int
blur_rows(float *px, int w, int h, int c, const float *k, int r, float *line,
	  float *acc, const lb_cancel *stop, lb_error *err)
{
	size_t rowlen = (size_t)w * c;

	for (int y = 0; y < h; y++) {
		float *row = px + (size_t)y * rowlen;

		if (lb_cancel_check(stop, err) < 0)
			return -1;

		for (int x = -r; x < w + r; x++) {
			int sx = x < 0 ? 0 : x >= w ? w - 1 : x;

			memcpy(line + (size_t)(x + r) * c, row + (size_t)sx * c,
			       sizeof(float) * c);
		}
		{
			const float *mid = line + (size_t)r * c;
			float wt = k[r];

			for (size_t i = 0; i < rowlen; i++)
				acc[i] = wt * mid[i];
		}
		for (int t = 1; t <= r; t++) {
			const float *lo = line + (size_t)(r - t) * c;
			const float *hi = line + (size_t)(r + t) * c;
			float wt = k[r + t];

			for (size_t i = 0; i < rowlen; i++)
				acc[i] += wt * (lo[i] + hi[i]);
		}
		memcpy(row, acc, sizeof(float) * rowlen);
	}
	return 0;
}

/* Vertical pass: accumulate whole rows at a time so memory is read in
 * order, taps t and -t together; `out` is a scratch image of the same
 * size. Both passes poll `stop` once a row (a row of a wide exemplar at
 * sigma 1 is a few tens of milliseconds) and leave px half blurred when
 * it says stop. */
LB_SIMD_CLONES static int
blur_cols(float *px, int w, int h, int c, const float *k, int r, float *out,
	  const lb_cancel *stop, lb_error *err)
{
	size_t rowlen = (size_t)w * c;

	for (int y = 0; y < h; y++) {
		float *dst = out + (size_t)y * rowlen;

		if (lb_cancel_check(stop, err) < 0)
			return -1;
		const float *mid = px + (size_t)y * rowlen;
		float wt = k[r];

		for (size_t i = 0; i < rowlen; i++)
			dst[i] = wt * mid[i];
		for (int t = 1; t <= r; t++) {
			int ylo = y - t < 0 ? 0 : y - t;
			int yhi = y + t >= h ? h - 1 : y + t;
			const float *lo = px + (size_t)ylo * rowlen;
			const float *hi = px + (size_t)yhi * rowlen;

			wt = k[r + t];
			for (size_t i = 0; i < rowlen; i++)
				dst[i] += wt * (lo[i] + hi[i]);
		}
	}
	memcpy(px, out, sizeof(float) * rowlen * h);
	return 0;
}

int
lb_gaussian_blur(lb_image *img, double sigma_px, lb_error *err)
{
	return lb_gaussian_blur_until(img, sigma_px, NULL, err);
}

int
lb_gaussian_blur_until(lb_image *img, double sigma_px, const lb_cancel *stop,
		       lb_error *err)
{
	int r, rc;
	float *k, *line, *tmp;
	size_t linelen;

	if (!(sigma_px > 0.0))
		return 0;
	k = lb_gaussian_kernel(sigma_px, &r, err);
	if (k == NULL)
		return -1;
	linelen = ((size_t)img->w + 2 * (size_t)r) * img->c;
	line = malloc(sizeof(float) * linelen);
	tmp = malloc(sizeof(float) * (size_t)img->w * img->h * img->c);
	if (line == NULL || tmp == NULL) {
		free(k);
		free(line);
		free(tmp);
		return lb_error_nomem(err, "blur scratch");
	}
	rc = blur_rows(img->px, img->w, img->h, img->c, k, r, line, tmp, stop,
		       err);
	if (rc == 0)
		rc = blur_cols(img->px, img->w, img->h, img->c, k, r, tmp, stop,
			       err);
	free(k);
	free(line);
	free(tmp);
	return rc;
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

/* For every pixel, the raster index of the nearest pixel with alpha > 0
 * (itself when opaque). Returns 0, or -1 (no opaque pixel, or no memory). */
static int
nearest_opaque(const lb_image *img, uint32_t *nearest, lb_error *err)
{
	int w = img->w, h = img->h, n = w > h ? w : h;
	double *col = malloc(sizeof(double) * (size_t)w * h);
	int *rowof = malloc(sizeof(int) * (size_t)w * h);
	double *f = calloc((size_t)n, sizeof(double)), *d = malloc(sizeof(double) * n);
	double *z = malloc(sizeof(double) * (n + 1));
	int *arg = malloc(sizeof(int) * n), *v = malloc(sizeof(int) * n);
	int ret = -1, any = 0;

	if (!col || !rowof || !f || !d || !z || !arg || !v) {
		lb_error_nomem(err, "rim fill");
		goto out;
	}
	/* columns: distance to the nearest opaque pixel in the same column */
	for (int x = 0; x < w; x++) {
		for (int y = 0; y < h; y++) {
			float a = img->px[((size_t)y * w + x) * img->c + img->c - 1];

			f[y] = a > 0.0f ? 0.0 : EDT_INF;
			any |= a > 0.0f;
		}
		edt_1d(f, h, d, arg, v, z);
		for (int y = 0; y < h; y++) {
			col[(size_t)y * w + x] = d[y];
			rowof[(size_t)y * w + x] = arg[y];
		}
	}
	if (!any) {
		lb_error_set(err, LB_EINVAL, "exemplar",
			     "exemplar: the image is fully transparent (no pixel has alpha > 0)");
		goto out;
	}
	/* rows: combine the column distances */
	for (int y = 0; y < h; y++) {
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
	free(f);
	free(d);
	free(z);
	free(arg);
	free(v);
	return ret;
}

/* 3-channel copy of the exemplar's colour, gray replicated, rim filled. */
static lb_image *
exemplar_rgb(const lb_image *img, lb_error *err)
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
		if (nearest_opaque(img, nearest, err) < 0)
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

/* The disc the alpha paints: see lb_exemplar.disc. */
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

lb_exemplar *
lb_exemplar_new(const lb_image *img, double sigma, lb_error *err)
{
	return lb_exemplar_new_until(img, sigma, NULL, err);
}

lb_exemplar *
lb_exemplar_new_until(const lb_image *img, double sigma, const lb_cancel *stop,
		      lb_error *err)
{
	lb_exemplar *ex = calloc(1, sizeof *ex);
	size_t n;

	if (ex == NULL) {
		lb_error_nomem(err, "exemplar");
		return NULL;
	}
	ex->s = exemplar_rgb(img, err);
	if (ex->s == NULL)
		goto fail;
	ex->base = lb_image_dup(ex->s, err);
	if (ex->base == NULL ||
	    lb_gaussian_blur_until(ex->base, sigma * img->w, stop, err) < 0)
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
	lb_exemplar_free(ex);
	return NULL;
}

void
lb_exemplar_free(lb_exemplar *ex)
{
	if (ex == NULL)
		return;
	lb_image_free(ex->s);
	lb_image_free(ex->base);
	lb_image_free(ex->detail);
	free(ex);
}
