/* Gaussian blurs of interleaved float images, clamp-to-edge: the exact
 * separable one, and a stand-in for a large sigma that blurs on cells
 * (lb_gaussian_blur_cells_until). */
#include "blur.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "simd.h"

/* the cells' sigma, in cells: a well-sampled Gaussian */
#define COARSE_SIGMA_PX 8.0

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

/* One pass of lb_gaussian_blur_cells_until along n items of `len` floats each (a row's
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
int
lb_gaussian_blur_cells_until(lb_image *img, double sigma_px,
			     const lb_cancel *stop, lb_error *err)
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
