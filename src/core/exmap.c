/* Where each normal is painted (exmap.h): the normal grid of an
 * exemplar's own normal map, its push-pull filled virtual lit sphere, the
 * reflection of its layers into the unpainted area, and its coverage. */
#include "exmap.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "plan.h"
#include "separate.h"

#define EXMAP_MIN_SIDE 16
#define EXMAP_MAX_SIDE 512

int
lb_exmap_side(int w, int h)
{
	int s = w > h ? w : h;

	return s < EXMAP_MIN_SIDE ? EXMAP_MIN_SIDE :
	       s > EXMAP_MAX_SIDE ? EXMAP_MAX_SIDE : s;
}

void
lb_exmap_free(lb_exmap *m)
{
	if (m == NULL)
		return;
	free(m->mask);
	free(m->place);
	free(m->shown);
	free(m->cell_of);
	free(m->nearest);
	free(m);
}

/* The painted area: see lb_exmap_new. */
static uint32_t
painted_mask(const lb_guide *exn, const lb_image *ex, uint8_t *mask)
{
	size_t npx = (size_t)exn->w * exn->h;
	int ea = ex != NULL && (ex->c == 2 || ex->c == 4);
	uint32_t n = 0;

	for (size_t i = 0; i < npx; i++) {
		mask[i] = exn->alpha[i] >= 0.5f &&
			  (!ea || ex->px[i * ex->c + ex->c - 1] > 0.0f);
		n += mask[i];
	}
	if (n == 0)
		for (uint32_t j = 0; j < exn->nfg; j++, n++)
			mask[exn->fg[j]] = 1;
	return n;
}

/* 3-4 chamfer distance of every painted pixel to the nearest unpainted
 * one (beyond the image's edge counts as unpainted). */
static void
chamfer_depth(const uint8_t *mask, int w, int h, int32_t *d)
{
	const int32_t big = INT32_MAX / 4;

	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			size_t i = (size_t)y * w + x;
			int32_t v;

			if (!mask[i]) {
				d[i] = 0;
				continue;
			}
			v = big;
			v = x > 0 ? (d[i - 1] + 3 < v ? d[i - 1] + 3 : v) : 3;
			if (y == 0) {
				v = 3;
			} else {
				const int32_t *u = d + i - w;

				if (u[0] + 3 < v)
					v = u[0] + 3;
				if (x > 0 && u[-1] + 4 < v)
					v = u[-1] + 4;
				if (x + 1 < w && u[1] + 4 < v)
					v = u[1] + 4;
				if (x + 1 == w)
					v = 3;
			}
			d[i] = v;
		}
	for (int y = h - 1; y >= 0; y--)
		for (int x = w - 1; x >= 0; x--) {
			size_t i = (size_t)y * w + x;
			int32_t v = d[i];

			if (!mask[i])
				continue;
			if (x + 1 < w && d[i + 1] + 3 < v)
				v = d[i + 1] + 3;
			if (x + 1 == w || y + 1 == h)
				v = 3;
			if (y + 1 < h) {
				const int32_t *b = d + i + w;

				if (b[0] + 3 < v)
					v = b[0] + 3;
				if (x > 0 && b[-1] + 4 < v)
					v = b[-1] + 4;
				if (x + 1 < w && b[1] + 4 < v)
					v = b[1] + 4;
			}
			d[i] = v;
		}
}

/* Fill the empty cells of `place` (filled[c] = 0) from their nearest
 * filled cell: breadth first from the filled cells in index order,
 * neighbours left, right, up, down. */
static int
bfs_fill(int G, uint32_t *place, uint8_t *filled, lb_error *err)
{
	size_t n = (size_t)G * G, head = 0, tail = 0;
	uint32_t *q = malloc(sizeof(uint32_t) * n);

	if (q == NULL)
		return lb_error_nomem(err, "exemplar normal grid");
	for (size_t c = 0; c < n; c++)
		if (filled[c])
			q[tail++] = (uint32_t)c;
	while (head < tail) {
		uint32_t c = q[head++];
		int x = (int)(c % (uint32_t)G), y = (int)(c / (uint32_t)G);
		int nb[4][2] = { { x - 1, y }, { x + 1, y }, { x, y - 1 }, { x, y + 1 } };

		for (int k = 0; k < 4; k++) {
			size_t b;

			if (nb[k][0] < 0 || nb[k][0] >= G || nb[k][1] < 0 || nb[k][1] >= G)
				continue;
			b = (size_t)nb[k][1] * G + nb[k][0];
			if (filled[b])
				continue;
			filled[b] = 1;
			place[b] = place[c];
			q[tail++] = (uint32_t)b;
		}
	}
	free(q);
	return 0;
}

lb_exmap *
lb_exmap_new(const lb_guide *exn, const lb_image *exemplar, lb_error *err)
{
	lb_exmap *m = calloc(1, sizeof *m);
	size_t npx = (size_t)exn->w * exn->h, ncell;
	int32_t *depth = NULL, *best = NULL;
	uint8_t *filled = NULL;
	int G;

	if (m == NULL) {
		lb_error_nomem(err, "exemplar normal grid");
		return NULL;
	}
	if (exn->nfg == 0) {
		lb_error_set_id(err, LB_EINVAL, LB_FIELD_ID(exemplar_normals),
				"shows no normal (all transparent or black)");
		goto fail;
	}
	m->w = exn->w;
	m->h = exn->h;
	m->G = G = lb_exmap_side(exn->w, exn->h);
	ncell = (size_t)G * G;
	m->mask = malloc(npx);
	m->place = malloc(sizeof(uint32_t) * ncell);
	m->shown = calloc(ncell, 1);
	m->cell_of = malloc(sizeof(uint32_t) * npx);
	m->nearest = malloc(sizeof(uint32_t) * npx);
	depth = malloc(sizeof(int32_t) * npx);
	best = malloc(sizeof(int32_t) * ncell);
	filled = calloc(ncell, 1);
	if (!m->mask || !m->place || !m->shown || !m->cell_of || !m->nearest || !depth || !best || !filled) {
		lb_error_nomem(err, "exemplar normal grid");
		goto fail;
	}
	m->npainted = painted_mask(exn, exemplar, m->mask);
	if (lb_nearest_set(m->mask, exn->w, exn->h, m->nearest, NULL, err) < 0)
		goto fail;
	chamfer_depth(m->mask, exn->w, exn->h, depth);
	for (size_t c = 0; c < ncell; c++)
		best[c] = -1;
	for (size_t i = 0; i < npx; i++) {
		uint32_t c;

		if (!m->mask[i])
			continue;
		c = m->cell_of[i] = lb_exmap_cell(m, exn->n + i * 3);
		if (depth[i] > best[c]) {	/* ties: the lowest index */
			best[c] = depth[i];
			m->place[c] = (uint32_t)i;
			filled[c] = 1;
		}
	}
	for (int y = 0; y < G; y++)
		for (int x = 0; x < G; x++) {
			if (!filled[(size_t)y * G + x])
				continue;
			for (int dy = -1; dy <= 1; dy++)
				for (int dx = -1; dx <= 1; dx++)
					if (x + dx >= 0 && x + dx < G &&
					    y + dy >= 0 && y + dy < G)
						m->shown[(size_t)(y + dy) * G + x + dx] = 1;
		}
	if (bfs_fill(G, m->place, filled, err) < 0)
		goto fail;
	free(depth);
	free(best);
	free(filled);
	return m;
fail:
	free(depth);
	free(best);
	free(filled);
	lb_exmap_free(m);
	return NULL;
}

double
lb_exmap_coverage(const lb_exmap *m, const lb_guide *g)
{
	uint32_t n = 0;

	if (g->nfg == 0)
		return 1.0;
	for (uint32_t j = 0; j < g->nfg; j++)
		n += lb_exmap_shows(m, g->n + (size_t)g->fg[j] * 3);
	return (double)n / (double)g->nfg;
}

/* Push-pull: fill the empty cells of a G x G grid of (r, g, b, weight)
 * sums: pull to coarser levels by adding 2 x 2 cells, then push back,
 * each cell its own mean where its weight is >= 1, blended with the
 * coarser level's bilinear value below. `out` gets G x G colours. */
static int
push_pull(const float *sum, int G, float *out, lb_error *err)
{
	int nlev = 1, sides[32];
	float *lev[32] = { 0 };
	int rc = -1;

	sides[0] = G;
	while (sides[nlev - 1] > 1 && nlev < 32) {
		sides[nlev] = (sides[nlev - 1] + 1) / 2;
		nlev++;
	}
	for (int l = 0; l < nlev; l++) {
		lev[l] = calloc((size_t)sides[l] * sides[l] * 4, sizeof(float));
		if (lev[l] == NULL) {
			lb_error_nomem(err, "push-pull");
			goto out;
		}
	}
	memcpy(lev[0], sum, sizeof(float) * 4 * (size_t)G * G);
	/* pull with the [1 3 3 1] / 4 kernel a direction (the coarse cell
	 * and half a cell around it), so that a coarse cell next to the
	 * painted area sees it and the fill meets the painting without a
	 * step */
	for (int l = 1; l < nlev; l++) {
		static const float k4[4] = { 0.25f, 0.75f, 0.75f, 0.25f };
		int s = sides[l], f = sides[l - 1];

		for (int Y = 0; Y < s; Y++)
			for (int X = 0; X < s; X++) {
				float *b = lev[l] + ((size_t)Y * s + X) * 4;

				for (int j = 0; j < 4; j++) {
					int y = 2 * Y - 1 + j;

					if (y < 0 || y >= f)
						continue;
					for (int i = 0; i < 4; i++) {
						int x = 2 * X - 1 + i;
						const float *a;
						float k = k4[i] * k4[j];

						if (x < 0 || x >= f)
							continue;
						a = lev[l - 1] + ((size_t)y * f + x) * 4;
						for (int c = 0; c < 4; c++)
							b[c] += k * a[c];
					}
				}
			}
	}
	/* push: every level's sums become colours, coarsest first */
	for (int l = nlev - 1; l >= 0; l--) {
		int s = sides[l];

		for (int y = 0; y < s; y++)
			for (int x = 0; x < s; x++) {
				float *a = lev[l] + ((size_t)y * s + x) * 4;
				float wgt = a[3], own[3] = { 0, 0, 0 }, up[3] = { 0, 0, 0 };
				float k;

				if (wgt > 0.0f)
					for (int c = 0; c < 3; c++)
						own[c] = a[c] / wgt;
				if (l + 1 < nlev) {
					int cs = sides[l + 1];
					float cx = ((float)x + 0.5f) * 0.5f - 0.5f;
					float cy = ((float)y + 0.5f) * 0.5f - 0.5f;
					int x0 = (int)floorf(cx), y0 = (int)floorf(cy);
					float fx = cx - (float)x0, fy = cy - (float)y0;
					int x1 = x0 + 1, y1 = y0 + 1;

					x0 = x0 < 0 ? 0 : x0;
					y0 = y0 < 0 ? 0 : y0;
					x1 = x1 >= cs ? cs - 1 : x1;
					y1 = y1 >= cs ? cs - 1 : y1;
					for (int c = 0; c < 3; c++) {
						const float *L = lev[l + 1];
						float t = L[((size_t)y0 * cs + x0) * 4 + c] * (1 - fx) +
							  L[((size_t)y0 * cs + x1) * 4 + c] * fx;
						float b = L[((size_t)y1 * cs + x0) * 4 + c] * (1 - fx) +
							  L[((size_t)y1 * cs + x1) * 4 + c] * fx;

						up[c] = t * (1 - fy) + b * fy;
					}
				}
				k = wgt >= 1.0f ? 1.0f : wgt;
				if (l + 1 == nlev)
					k = 1.0f;
				for (int c = 0; c < 3; c++)
					a[c] = k * own[c] + (1.0f - k) * up[c];
				/* a[3] keeps the weight for nothing more */
			}
	}
	for (size_t i = 0; i < (size_t)G * G; i++)
		for (int c = 0; c < 3; c++)
			out[i * 3 + c] = lev[0][i * 4 + c];
	rc = 0;
out:
	for (int l = 0; l < nlev; l++)
		free(lev[l]);
	return rc;
}

lb_image *
lb_exmap_sphere(const lb_exmap *m, const lb_image *img, lb_error *err)
{
	int G = m->G;
	size_t npx = (size_t)m->w * m->h, ncell = (size_t)G * G;
	float *sum = calloc(ncell * 4, sizeof(float));
	float *grid = malloc(sizeof(float) * ncell * 3);
	lb_image *out = NULL;

	if (sum == NULL || grid == NULL) {
		lb_error_nomem(err, "virtual lit sphere");
		goto out;
	}
	for (size_t i = 0; i < npx; i++) {
		uint32_t c;

		if (!m->mask[i])
			continue;
		c = m->cell_of[i];
		for (int k = 0; k < 3; k++)
			sum[(size_t)c * 4 + k] += img->px[i * 3 + k];
		sum[(size_t)c * 4 + 3] += 1.0f;
	}
	if (push_pull(sum, G, grid, err) < 0)
		goto out;
	if ((out = lb_image_new(m->w, m->h, 3, err)) == NULL)
		goto out;
	for (int y = 0; y < m->h; y++)
		for (int x = 0; x < m->w; x++) {
			float nx = ((float)x + 0.5f) / (float)m->w * 2.0f - 1.0f;
			float ny = 1.0f - ((float)y + 0.5f) / (float)m->h * 2.0f;
			float r2 = nx * nx + ny * ny, gx, gy, fx, fy;
			int x0, y0, x1, y1;
			float *o = out->px + ((size_t)y * m->w + x) * 3;

			if (r2 > 1.0f) {
				float s = 1.0f / sqrtf(r2);

				nx *= s;
				ny *= s;
			}
			gx = (nx + 1.0f) * 0.5f * (float)G - 0.5f;
			gy = (1.0f - ny) * 0.5f * (float)G - 0.5f;
			x0 = (int)floorf(gx);
			y0 = (int)floorf(gy);
			fx = gx - (float)x0;
			fy = gy - (float)y0;
			x1 = x0 + 1;
			y1 = y0 + 1;
			x0 = x0 < 0 ? 0 : x0 >= G ? G - 1 : x0;
			y0 = y0 < 0 ? 0 : y0 >= G ? G - 1 : y0;
			x1 = x1 < 0 ? 0 : x1 >= G ? G - 1 : x1;
			y1 = y1 < 0 ? 0 : y1 >= G ? G - 1 : y1;
			for (int c = 0; c < 3; c++) {
				float t = grid[((size_t)y0 * G + x0) * 3 + c] * (1 - fx) +
					  grid[((size_t)y0 * G + x1) * 3 + c] * fx;
				float b = grid[((size_t)y1 * G + x0) * 3 + c] * (1 - fx) +
					  grid[((size_t)y1 * G + x1) * 3 + c] * fx;

				o[c] = t * (1 - fy) + b * fy;
			}
		}
out:
	free(sum);
	free(grid);
	return out;
}

int
lb_exmap_disc(const lb_exmap *m, float disc[3])
{
	double sx = 0.0, sy = 0.0, n = 0.0, cx, cy, r;
	uint32_t off = 0;

	disc[0] = disc[1] = disc[2] = 0.0f;
	for (int y = 0; y < m->h; y++)
		for (int x = 0; x < m->w; x++)
			if (m->mask[(size_t)y * m->w + x]) {
				sx += x + 0.5;
				sy += y + 0.5;
				n += 1.0;
			}
	if (n < 16.0)
		return 0;
	cx = sx / n;
	cy = sy / n;
	r = fmax(sqrt(n / M_PI) - 0.5, 0.5);
	for (int y = 0; y < m->h; y++)
		for (int x = 0; x < m->w; x++) {
			double d = hypot(x + 0.5 - cx, y + 0.5 - cy);
			int in = m->mask[(size_t)y * m->w + x];

			off += (in && d > r + 1.5) || (!in && d < r - 1.0);
		}
	if ((double)off > 0.005 * n)
		return 0;
	disc[0] = (float)cx;
	disc[1] = (float)cy;
	disc[2] = (float)r;
	return 1;
}

void
lb_exmap_extend(const lb_exmap *m, lb_image *const *layers, int nlayers)
{
	size_t npx = (size_t)m->w * m->h;
	const uint32_t *f = m->nearest;

	for (size_t i = 0; i < npx; i++) {
		long px = (long)(i % (size_t)m->w), py = (long)(i / (size_t)m->w);
		long fx = (long)(f[i] % (uint32_t)m->w), fy = (long)(f[i] / (uint32_t)m->w);
		long rx = 2 * fx - px, ry = 2 * fy - py;
		size_t src = f[i];

		if (m->mask[i])
			continue;
		if (rx >= 0 && rx < m->w && ry >= 0 && ry < m->h &&
		    m->mask[(size_t)ry * m->w + rx])
			src = (size_t)ry * m->w + rx;
		for (int l = 0; l < nlayers; l++)
			for (int c = 0; c < 3; c++)
				layers[l]->px[i * 3 + c] = layers[l]->px[src * 3 + c];
	}
}

lb_raster *
lb_exemplar_coverage_sphere(const lb_guide *exn, int size, lb_error *err)
{
	lb_exmap *m;
	lb_raster *r;

	if (size < 1 || size > LB_IMAGE_MAX_SIDE) {
		lb_error_set(err, LB_EINVAL, "size", "size: must be 1..%d",
			     LB_IMAGE_MAX_SIDE);
		return NULL;
	}
	if ((m = lb_exmap_new(exn, NULL, err)) == NULL)
		return NULL;
	if ((r = lb_raster_new(size, size, 4, 8, err)) == NULL) {
		lb_exmap_free(m);
		return NULL;
	}
	for (int y = 0; y < size; y++)
		for (int x = 0; x < size; x++) {
			float n[3];
			unsigned char *o = r->data + (size_t)y * r->stride + (size_t)x * 4;

			n[0] = ((float)x + 0.5f) / (float)size * 2.0f - 1.0f;
			n[1] = 1.0f - ((float)y + 0.5f) / (float)size * 2.0f;
			if (n[0] * n[0] + n[1] * n[1] > 1.0f)
				continue;	/* transparent */
			n[2] = sqrtf(1.0f - n[0] * n[0] - n[1] * n[1]);
			if (lb_exmap_shows(m, n)) {
				o[0] = o[1] = o[2] = o[3] = 255;
			} else {
				o[0] = o[1] = o[2] = 128;
				o[3] = 64;
			}
		}
	lb_exmap_free(m);
	return r;
}
