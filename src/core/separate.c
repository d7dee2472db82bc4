/* Exemplar preparation: fill the transparent rim from the nearest painted
 * pixel, then split into a Gaussian base and a signed detail layer. */
#include "separate.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "simd.h"

/* The separation's blur at a large sigma (coarse_blur): above both of
 * these it blurs a smaller copy; at or below either, every pixel. */
#define COARSE_MIN_SIGMA 0.1		/* of the exemplar's width */
#define COARSE_MIN_SIGMA_PX 32.0
/* the smaller copy's sigma, in its pixels: a well-sampled Gaussian */
#define COARSE_SIGMA_PX 8.0
/* coarse_blur's time is about an exact blur's of this radius, whatever
 * sigma is (measured: a 2048^2 exemplar, sigma 0.11 to 1, 0.03-0.05 s
 * over sigma 0's; sigma 0.1, radius 615, exact: 1.8 s) */
#define COARSE_EQUIV_RADIUS 10.0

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

/* One pass of coarse_blur along n items of `len` floats each (a row's
 * pixels, or the image's rows), item i at line + i * len, clamp to edge:
 * the items averaged in cells of s (the last cell padded with the last
 * item, which is what clamp-to-edge reads there), rk cells of the edge
 * items added on either side (so the kernel reads the clamped image, as
 * the exact blur does), the cells blurred with kernel k (radius rk), and
 * every item put back by linear interpolation between the two cells
 * about it. `cells` holds (ceil(n/s) + 2 rk) * len floats, `out`
 * (ceil(n/s) + 2) * len. */
static void
coarse_line(float *line, int n, size_t len, int s, const float *k, int rk,
	    float *cells, float *out)
{
	int m = (n + s - 1) / s, M = m + 2 * rk;

	for (int j = 0; j < M; j++) {
		float *cj = cells + (size_t)j * len;
		int cell = j - rk;

		if (cell < 0 || cell >= m) {
			memcpy(cj, line + (size_t)(cell < 0 ? 0 : n - 1) * len,
			       sizeof(float) * len);
			continue;
		}
		memset(cj, 0, sizeof(float) * len);
		for (int t = 0; t < s; t++) {
			int i = cell * s + t;
			const float *src = line + (size_t)(i < n ? i : n - 1) * len;

			for (size_t q = 0; q < len; q++)
				cj[q] += src[q];
		}
		for (size_t q = 0; q < len; q++)
			cj[q] /= (float)s;
	}
	/* the blurred cells rk - 1 .. rk + m, which the items fall between */
	for (int j = 0; j < m + 2; j++) {
		float *oj = out + (size_t)j * len;
		int c0 = rk - 1 + j;

		for (size_t q = 0; q < len; q++)
			oj[q] = k[rk] * cells[(size_t)c0 * len + q];
		for (int t = 1; t <= rk; t++) {
			int lo = c0 - t < 0 ? 0 : c0 - t;
			int hi = c0 + t >= M ? M - 1 : c0 + t;
			const float *pl = cells + (size_t)lo * len;
			const float *ph = cells + (size_t)hi * len;

			for (size_t q = 0; q < len; q++)
				oj[q] += k[rk + t] * (pl[q] + ph[q]);
		}
	}
	for (int i = 0; i < n; i++) {
		/* item i's centre in cells, 1 for the first real cell's */
		double u = (i - (s - 1) / 2.0) / s + 1.0;
		int j0 = (int)floor(u);
		float a = (float)(u - j0);
		const float *p0 = out + (size_t)j0 * len, *p1 = p0 + len;
		float *dst = line + (size_t)i * len;

		for (size_t q = 0; q < len; q++)
			dst[q] = p0[q] + a * (p1[q] - p0[q]);
	}
}

/* A Gaussian of a large sigma_px, cheaply: each pass averages the pixels
 * in cells of s ~ sigma_px / COARSE_SIGMA_PX, blurs the cells, and
 * interpolates back (coarse_line). The cells add a box of s (variance
 * about s^2/12) and the interpolation a tent (s^2/6), so the cells'
 * sigma is sqrt(sigma_px^2 - s^2/4) / s. What is blurred at sigma_px >=
 * 8 s varies slowly over s pixels, so the difference from the exact
 * blur is a small fraction of an 8-bit step (test_separate.c bounds
 * it); the cost is O(w h), whatever sigma is, instead of O(w h
 * sigma_px). Polls `stop` once a row. */
static int
coarse_blur(lb_image *img, double sigma_px, const lb_cancel *stop,
	    lb_error *err)
{
	int w = img->w, h = img->h, c = img->c, rk, rc = -1;
	int s = (int)floor(sigma_px / COARSE_SIGMA_PX);
	size_t rowlen = (size_t)w * c, most;
	double ss;
	float *k, *cells = NULL, *out = NULL;

	if (s < 2)
		s = 2;
	ss = sqrt(fmax(sigma_px * sigma_px - s * (double)s / 4.0, 1.0)) / s;
	k = lb_gaussian_kernel(ss, &rk, err);
	if (k == NULL)
		return -1;
	/* scratch for the longer of the two passes' lines */
	most = (size_t)((w > h ? w : h) + s - 1) / s + 2 * (size_t)rk + 2;
	cells = malloc(sizeof(float) * most * rowlen);
	out = malloc(sizeof(float) * most * rowlen);
	if (cells == NULL || out == NULL) {
		lb_error_nomem(err, "blur scratch");
		goto done;
	}
	for (int y = 0; y < h; y++) {
		if (lb_cancel_check(stop, err) < 0)
			goto done;
		coarse_line(img->px + (size_t)y * rowlen, w, (size_t)c, s, k, rk,
			    cells, out);
	}
	if (lb_cancel_check(stop, err) < 0)
		goto done;
	coarse_line(img->px, h, rowlen, s, k, rk, cells, out);
	rc = 0;
done:
	free(k);
	free(cells);
	free(out);
	return rc;
}

/* The base's blur: coarse_blur at a sigma above both COARSE_MIN_*, else
 * the exact one, so that the default sigma (0.03) blurs as it always
 * has, bit for bit. */
static int
separation_blur(lb_image *base, double sigma, const lb_cancel *stop,
		lb_error *err)
{
	double sigma_px = sigma * base->w;

	if (sigma > COARSE_MIN_SIGMA && sigma_px > COARSE_MIN_SIGMA_PX)
		return coarse_blur(base, sigma_px, stop, err);
	return lb_gaussian_blur_until(base, sigma_px, stop, err);
}

double
lb_exemplar_blur_radius(int width, double sigma)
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

/* For every pixel, the raster index of the nearest pixel with alpha > 0
 * (itself when opaque). Returns 0, or -1 (no opaque pixel, no memory, or
 * `stop`, polled once a column and once a row). */
static int
nearest_opaque(const lb_image *img, uint32_t *nearest, const lb_cancel *stop,
	       lb_error *err)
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
		if (lb_cancel_check(stop, err) < 0)
			goto out;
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
	free(f);
	free(d);
	free(z);
	free(arg);
	free(v);
	return ret;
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
	ex->s = exemplar_rgb(img, stop, err);
	if (ex->s == NULL)
		goto fail;
	ex->base = lb_image_dup(ex->s, err);
	if (ex->base == NULL ||
	    separation_blur(ex->base, sigma, stop, err) < 0)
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
