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

size_t
lb_exmap_bytes(int w, int h)
{
	size_t g = (size_t)lb_exmap_side(w, h), cells = g * g, px = (size_t)w * h;
	size_t gc = g / LB_EXMAP_COARSE >= 4 ? g / LB_EXMAP_COARSE : 4;

	return sizeof(lb_exmap) +
	       cells * (3 * sizeof(uint32_t) + 1) + sizeof(uint32_t) +	/* place, from, cell_start, shown */
	       (gc * gc + 1) * sizeof(uint32_t) +			/* coarse_start */
	       (gc * gc + 1) * sizeof(uint32_t) +			/* run_start */
	       px * 2 * sizeof(uint32_t) +				/* run: at most one a pixel */
	       px * 4 * sizeof(uint16_t);				/* cell_xy, coarse_xy */
}

void
lb_exmap_free(lb_exmap *m)
{
	if (m == NULL)
		return;
	free(m->mask);
	free(m->place);
	free(m->from);
	free(m->cell_start);
	free(m->cell_xy);
	free(m->coarse_start);
	free(m->coarse_xy);
	free(m->run_start);
	free(m->run);
	free(m->shown);
	free(m->cell_of);
	free(m->nearest);
	free(m);
}

void
lb_exmap_trim(lb_exmap *m)
{
	free(m->mask);
	free(m->nearest);
	free(m->cell_of);
	m->mask = NULL;
	m->nearest = NULL;
	m->cell_of = NULL;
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
 * one (beyond the image's edge counts as unpainted: the edge's painted
 * pixels are at 3), in a forward and a backward pass. */
static inline int32_t
min32(int32_t a, int32_t b)
{
	return a < b ? a : b;
}

static void
chamfer_depth(const uint8_t *mask, int w, int h, int32_t *d)
{
	for (int y = 0; y < h; y++) {
		const uint8_t *mr = mask + (size_t)y * w;
		int32_t *r = d + (size_t)y * w;
		const int32_t *u = y > 0 ? r - w : r;

		r[0] = mr[0] ? 3 : 0;
		for (int x = 1; x + 1 < w; x++)
			r[x] = !mr[x] ? 0 : y == 0 ? 3 :
			       min32(min32(r[x - 1] + 3, u[x] + 3),
				     min32(u[x - 1] + 4, u[x + 1] + 4));
		if (w > 1)
			r[w - 1] = mr[w - 1] ? 3 : 0;
	}
	if (h > 0) {	/* the bottom row is at the edge */
		const uint8_t *mr = mask + (size_t)(h - 1) * w;
		int32_t *r = d + (size_t)(h - 1) * w;

		for (int x = 0; x < w; x++)
			r[x] = mr[x] ? 3 : 0;
	}
	for (int y = h - 2; y >= 0; y--) {
		const uint8_t *mr = mask + (size_t)y * w;
		int32_t *r = d + (size_t)y * w;
		const int32_t *b = r + w;

		for (int x = w - 2; x >= 1; x--)
			if (mr[x])
				r[x] = min32(min32(r[x], r[x + 1] + 3),
					     min32(b[x] + 3,
						   min32(b[x - 1] + 4, b[x + 1] + 4)));
	}
}

/* Give every empty cell (filled[c] = 0) the filled cell nearest it in
 * `from` (filled cells hold themselves): breadth first from the filled
 * cells in index order, neighbours left, right, up, down. */
static int
bfs_fill(int G, uint32_t *from, uint8_t *filled, lb_error *err)
{
	size_t n = (size_t)G * G, head = 0, tail = 0;
	uint32_t *q = malloc(sizeof(uint32_t) * n);

	if (q == NULL)
		return lb_error_nomem(err, "exemplar normal grid");
	for (size_t c = 0; c < n; c++)
		if (filled[c]) {
			from[c] = (uint32_t)c;
			q[tail++] = (uint32_t)c;
		}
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
			from[b] = from[c];
			q[tail++] = (uint32_t)b;
		}
	}
	free(q);
	return 0;
}

/* The coarse cell of cell c. */
static inline uint32_t
coarse_of(const lb_exmap *m, uint32_t c)
{
	uint32_t x = c % (uint32_t)m->G, y = c / (uint32_t)m->G;

	return (y * (uint32_t)m->Gc / (uint32_t)m->G) * (uint32_t)m->Gc +
	       x * (uint32_t)m->Gc / (uint32_t)m->G;
}

/* The coarse lists (lb_exmap_new): coarse_start counted, the painted
 * pixels walked tile by tile (m->tw tiles a row of LB_EXMAP_TILE pixels,
 * each tile's in raster order) into their coarse cell's list (cco: the
 * coarse cell of each cell), and each list's runs of one tile found.
 * fill: room for Gc * Gc counts. */
static int
coarse_by_tile(lb_exmap *m, int w, int h, const uint16_t *cco, int32_t *fill,
	       lb_error *err)
{
	const int T = LB_EXMAP_TILE, th = (h + T - 1) / T;
	const size_t nc = (size_t)m->Gc * m->Gc;
	uint32_t k = 0;

	m->tw = (w + T - 1) / T;
	for (size_t c = 0; c < nc; c++)
		m->coarse_start[c + 1] += m->coarse_start[c];
	memset(fill, 0, sizeof(int32_t) * nc);
	for (int ty = 0; ty < th; ty++)
		for (int tx = 0; tx < m->tw; tx++)
			for (int y = ty * T; y < h && y < ty * T + T; y++)
				for (int x = tx * T; x < w && x < tx * T + T; x++) {
					size_t i = (size_t)y * w + x;
					uint32_t c, j;

					if (!m->mask[i])
						continue;
					c = cco[m->cell_of[i]];
					j = m->coarse_start[c] + (uint32_t)fill[c]++;
					m->coarse_xy[j * 2] = (uint16_t)x;
					m->coarse_xy[j * 2 + 1] = (uint16_t)y;
				}
	/* the runs, room for one a pixel, then trimmed */
	m->run_start = malloc(sizeof(uint32_t) * (nc + 1));
	m->run = malloc(sizeof(uint32_t) * 2 * (m->npainted ? m->npainted : 1));
	if (m->run_start == NULL || m->run == NULL)
		return lb_error_nomem(err, "exemplar normal grid");
	for (size_t c = 0; c < nc; c++) {
		uint32_t e = m->coarse_start[c + 1], last = UINT32_MAX;

		m->run_start[c] = k;
		for (uint32_t j = m->coarse_start[c]; j < e; j++) {
			const uint16_t *xy = m->coarse_xy + (size_t)j * 2;
			uint32_t t = (uint32_t)(xy[1] / T) << 16 | (uint32_t)(xy[0] / T);

			if (t != last) {
				m->run[k * 2] = last = t;
				m->run[k * 2 + 1] = j;
				k++;
			}
		}
	}
	m->run_start[nc] = k;
	if (k > 0) {
		uint32_t *r = realloc(m->run, sizeof(uint32_t) * 2 * k);

		m->run = r != NULL ? r : m->run;
	}
	return 0;
}

lb_exmap *
lb_exmap_new(const lb_guide *exn, const lb_image *exemplar, lb_error *err)
{
	lb_exmap *m = calloc(1, sizeof *m);
	size_t npx = (size_t)exn->w * exn->h, ncell;
	int32_t *depth = NULL, *best = NULL;
	uint8_t *filled = NULL;
	uint16_t *cco = NULL;
	struct cell_acc {
		int32_t depth;
		uint32_t px, n;
	} *acc = NULL;
	int G, side;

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
	m->from = malloc(sizeof(uint32_t) * ncell);
	m->cell_start = calloc(ncell + 1, sizeof(uint32_t));
	m->shown = calloc(ncell, 1);
	m->cell_of = malloc(sizeof(uint32_t) * npx);
	m->nearest = malloc(sizeof(uint32_t) * npx);
	depth = malloc(sizeof(int32_t) * npx);
	best = malloc(sizeof(int32_t) * ncell);
	filled = calloc(ncell, 1);
	cco = malloc(sizeof(uint16_t) * ncell);
	acc = malloc(sizeof(*acc) * ncell);
	if (!m->mask || !m->place || !m->from || !m->cell_start || !m->shown || !m->cell_of || !m->nearest || !depth || !best || !filled || !cco || !acc) {
		lb_error_nomem(err, "exemplar normal grid");
		goto fail;
	}
	m->npainted = painted_mask(exn, exemplar, m->mask);
	m->cell_xy = malloc(sizeof(uint16_t) * 2 * (m->npainted ? m->npainted : 1));
	m->Gc = G / LB_EXMAP_COARSE >= 4 ? G / LB_EXMAP_COARSE : 4;
	/* at least three coarse cells' sides in pixels, over twice a
	 * lit sphere's coarse cell (a square) across: see exmap.h */
	side = exn->w > exn->h ? exn->w : exn->h;
	m->reach = (float)(LB_EXMAP_REACH * side);
	if (m->reach < 3.0f * (float)side / (float)m->Gc)
		m->reach = 3.0f * (float)side / (float)m->Gc;
	m->coarse_start = calloc((size_t)m->Gc * m->Gc + 1, sizeof(uint32_t));
	m->coarse_xy = malloc(sizeof(uint16_t) * 2 * (m->npainted ? m->npainted : 1));
	if (m->cell_xy == NULL || m->coarse_start == NULL || m->coarse_xy == NULL) {
		lb_error_nomem(err, "exemplar normal grid");
		goto fail;
	}
	if (lb_nearest_set(m->mask, exn->w, exn->h, m->nearest, NULL, err) < 0)
		goto fail;
	chamfer_depth(m->mask, exn->w, exn->h, depth);
	/* each cell's deepest pixel and count, side by side (one cache
	 * line a pixel), then spread into place, filled and cell_start */
	for (size_t c = 0; c < ncell; c++) {
		acc[c].depth = -1;
		acc[c].n = 0;
	}
	for (size_t i = 0; i < npx; i++) {
		uint32_t c;

		if (!m->mask[i])
			continue;
		c = m->cell_of[i] = lb_exmap_cell(m, exn->n + i * 3);
		acc[c].n++;
		if (depth[i] > acc[c].depth) {	/* ties: the lowest index */
			acc[c].depth = depth[i];
			acc[c].px = (uint32_t)i;
		}
	}
	for (size_t c = 0; c < ncell; c++) {
		filled[c] = acc[c].depth >= 0;
		m->place[c] = filled[c] ? acc[c].px : 0;
		m->cell_start[c + 1] = acc[c].n;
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
	if (bfs_fill(G, m->from, filled, err) < 0)
		goto fail;
	for (size_t c = 0; c < ncell; c++)
		m->place[c] = m->place[m->from[c]];
	/* every cell's painted pixels, in raster order, and the coarse
	 * cells' counts (cco: each cell's coarse cell, as coarse_of) */
	for (size_t c = 0; c < ncell; c++)
		m->cell_start[c + 1] += m->cell_start[c];
	for (int y = 0; y < G; y++)
		for (int x = 0; x < G; x++)
			cco[(size_t)y * G + x] = (uint16_t)((y * m->Gc / G) * m->Gc +
							    x * m->Gc / G);
	for (size_t c = 0; c < ncell; c++)	/* now: where the next goes */
		acc[c].px = m->cell_start[c];
	for (int y = 0; y < m->h; y++)
		for (int x = 0; x < m->w; x++) {
			size_t i = (size_t)y * m->w + x;
			uint32_t c, k;

			if (!m->mask[i])
				continue;
			c = m->cell_of[i];
			k = acc[c].px++;
			m->cell_xy[k * 2] = (uint16_t)x;
			m->cell_xy[k * 2 + 1] = (uint16_t)y;
			m->coarse_start[cco[c] + 1]++;
		}
	/* the coarse cells' lists, each by tile (the tiles in raster
	 * order), each tile's pixels in raster order */
	if (coarse_by_tile(m, exn->w, exn->h, cco, best, err) < 0)
		goto fail;
	free(depth);
	free(best);
	free(filled);
	free(cco);
	free(acc);
	return m;
fail:
	free(depth);
	free(best);
	free(filled);
	free(cco);
	free(acc);
	lb_exmap_free(m);
	return NULL;
}

/* The pixel of cell c nearest (hx, hy) (pixel centres at +.5 removed)
 * if nearer than *bd (then *bd and *q updated), ties to the lowest
 * index: a cell of up to NEAR_LINEAR pixels is scanned whole, a bigger
 * one from hy's row outward (the cell's pixels are in raster order), at
 * most LB_EXMAP_NEAR_MAX looked at. Most cells hold a few pixels, and
 * the scan of those is what a frame's cluster places cost. */
#define NEAR_LINEAR 16

static inline void
near_pixel(const lb_exmap *m, const uint16_t *xy, float hx, float hy,
	   float *bd, uint32_t *q)
{
	float dx = (float)xy[0] - hx, dy = (float)xy[1] - hy;
	float d = dx * dx + dy * dy;

	if (d <= *bd) {
		uint32_t i = (uint32_t)xy[1] * (uint32_t)m->w + xy[0];

		if (d < *bd || i < *q) {
			*bd = d;
			*q = i;
		}
	}
}

static void
nearest_in_list(const lb_exmap *m, const uint16_t *xy, uint32_t a, uint32_t b,
		float hx, float hy, float *bd, uint32_t *q)
{
	uint32_t lo = a, hi = b;
	int scanned = 0;

	if (b - a <= NEAR_LINEAR) {
		for (uint32_t j = a; j < b; j++)
			near_pixel(m, xy + (size_t)j * 2, hx, hy, bd, q);
		return;
	}
	while (lo < hi) {
		uint32_t mid = lo + (hi - lo) / 2;

		if ((float)xy[mid * 2 + 1] < hy)
			lo = mid + 1;
		else
			hi = mid;
	}
	for (uint32_t j = lo; j > a; j--) {	/* rows above hy's first */
		float dy = (float)xy[(j - 1) * 2 + 1] - hy;

		if (dy * dy > *bd || scanned++ >= LB_EXMAP_NEAR_MAX)
			break;
		near_pixel(m, xy + (size_t)(j - 1) * 2, hx, hy, bd, q);
	}
	for (uint32_t j = lo; j < b; j++) {
		float dy = (float)xy[j * 2 + 1] - hy;

		if (dy * dy > *bd || scanned++ >= LB_EXMAP_NEAR_MAX)
			break;
		near_pixel(m, xy + (size_t)j * 2, hx, hy, bd, q);
	}
}

static inline void
nearest_in_cell(const lb_exmap *m, uint32_t c, float hx, float hy, float *bd,
		uint32_t *q)
{
	nearest_in_list(m, m->cell_xy, m->cell_start[c], m->cell_start[c + 1],
			hx, hy, bd, q);
}

#define NEAR_COARSE_MAX 1024

/* The squared distance from (hx, hy) to tile t's square (t: row << 16 |
 * column, as a run's). */
static inline float
tile_d2(uint32_t t, float hx, float hy)
{
	const float T = (float)LB_EXMAP_TILE;
	float x0 = (float)(t & 0xffffu) * T, y0 = (float)(t >> 16) * T;
	float dx = hx < x0 ? x0 - hx : hx > x0 + T ? hx - x0 - T : 0.0f;
	float dy = hy < y0 ? y0 - hy : hy > y0 + T ? hy - y0 - T : 0.0f;

	return dx * dx + dy * dy;
}

/* The pixels of run k (of coarse cell cc), each looked at; *scanned
 * counts them, up to NEAR_COARSE_MAX. */
static void
run_pixels(const lb_exmap *m, uint32_t cc, uint32_t k, float hx, float hy,
	   float *bd, uint32_t *q, int *scanned)
{
	uint32_t e = k + 1 < m->run_start[cc + 1] ? m->run[(k + 1) * 2 + 1] :
		     m->coarse_start[cc + 1];

	for (uint32_t j = m->run[k * 2 + 1]; j < e && *scanned < NEAR_COARSE_MAX; j++) {
		(*scanned)++;
		near_pixel(m, m->coarse_xy + (size_t)j * 2, hx, hy, bd, q);
	}
}

/* The runs of coarse cell cc in tile row r that could hold a pixel
 * within sqrt *bd of (hx, hy): from hx's tile (found by bisection)
 * rightwards, then leftwards, each way until a tile is too far, so that
 * the nearest found early bounds the rest. 0 when the row is farther
 * than sqrt *bd. */
static int
near_row(const lb_exmap *m, uint32_t cc, int r, float hx, float hy,
	 float *bd, uint32_t *q, int *scanned)
{
	const int T = LB_EXMAP_TILE;
	float top = (float)(r * T), bot = top + (float)T;
	float dy = hy < top ? top - hy : hy > bot ? hy - bot : 0.0f;
	uint32_t a = m->run_start[cc], b = m->run_start[cc + 1], lo = a, hi = b;
	uint32_t r0 = (uint32_t)r << 16, t;
	int tx = (int)floorf(hx / (float)T);

	if (dy * dy > *bd)
		return 0;
	tx = tx < 0 ? 0 : tx >= m->tw ? m->tw - 1 : tx;
	t = r0 + (uint32_t)tx;
	while (lo < hi) {
		uint32_t mid = lo + (hi - lo) / 2;

		if (m->run[mid * 2] < t)
			lo = mid + 1;
		else
			hi = mid;
	}
	for (uint32_t k = lo; k < b && m->run[k * 2] < r0 + 0x10000u &&
	     tile_d2(m->run[k * 2], hx, hy) <= *bd; k++)
		run_pixels(m, cc, k, hx, hy, bd, q, scanned);
	for (uint32_t k = lo; k > a && m->run[(k - 1) * 2] >= r0 &&
	     tile_d2(m->run[(k - 1) * 2], hx, hy) <= *bd; k--)
		run_pixels(m, cc, k - 1, hx, hy, bd, q, scanned);
	return 1;
}

/* Up to this many runs a coarse cell's are looked at one by one. */
#define NEAR_RUNS_LINEAR 48

/* The nearest pixel of coarse cell cc to (hx, hy) if nearer than sqrt
 * *bd, at most NEAR_COARSE_MAX pixels looked at: of a few runs, the run
 * of the nearest tile first and then every other run whose tile is
 * near enough; of more, a row of tiles at a time from hy's outward
 * (near_row). */
static void
nearest_coarse(const lb_exmap *m, uint32_t cc, float hx, float hy, float *bd,
	       uint32_t *q)
{
	const int T = LB_EXMAP_TILE, th = (m->h + T - 1) / T;
	uint32_t a = m->run_start[cc], b = m->run_start[cc + 1], kb = b;
	int ty = (int)floorf(hy / (float)T), up = 1, down = 1, scanned = 0;

	if (a == b || !(hy == hy) || !(hx == hx))
		return;
	if (b - a <= NEAR_RUNS_LINEAR) {
		float d[NEAR_RUNS_LINEAR], db = *bd;

		for (uint32_t k = a; k < b; k++) {
			d[k - a] = tile_d2(m->run[k * 2], hx, hy);
			if (d[k - a] <= db) {
				db = d[k - a];
				kb = k;
			}
		}
		if (kb == b)
			return;
		run_pixels(m, cc, kb, hx, hy, bd, q, &scanned);
		for (uint32_t k = a; k < b; k++)
			if (k != kb && d[k - a] <= *bd)
				run_pixels(m, cc, k, hx, hy, bd, q, &scanned);
		return;
	}
	ty = ty < 0 ? 0 : ty >= th ? th - 1 : ty;
	down = near_row(m, cc, ty, hx, hy, bd, q, &scanned);
	up = down;
	for (int k = 1; (up || down) && scanned < NEAR_COARSE_MAX; k++) {
		if (down)
			down = ty + k < th &&
			       near_row(m, cc, ty + k, hx, hy, bd, q, &scanned);
		if (up)
			up = ty - k >= 0 &&
			     near_row(m, cc, ty - k, hx, hy, bd, q, &scanned);
	}
}

/* With the nearest painted pixel of n's own normals *bd (squared) from
 * (hx, hy), farther than the reach: the nearest of n's coarse cell (or,
 * empty, of the 8 around it), when that is nearer by more than the
 * reach. The search looks no farther than that. */
static void
reach_coarse(const lb_exmap *m, uint32_t c, float hx, float hy, float *bd,
	     uint32_t *q)
{
	uint32_t cc = coarse_of(m, c), q2 = 0;
	int Gc = m->Gc, cx = (int)(cc % (uint32_t)Gc), cy = (int)(cc / (uint32_t)Gc);
	float lim = sqrtf(*bd) - m->reach, b2;

	if (!(lim > 0.0f))
		return;
	b2 = lim * lim;
	nearest_coarse(m, cc, hx, hy, &b2, &q2);
	if (m->coarse_start[cc + 1] == m->coarse_start[cc])
		for (int dy = -1; dy <= 1; dy++)
			for (int dx = -1; dx <= 1; dx++) {
				int x = cx + dx, y = cy + dy;

				if (x >= 0 && x < Gc && y >= 0 && y < Gc)
					nearest_coarse(m, (uint32_t)y * (uint32_t)Gc + (uint32_t)x,
						       hx, hy, &b2, &q2);
			}
	if (b2 < lim * lim) {	/* found one nearer */
		*bd = b2;
		*q = q2;
	}
}

/* The first stage of place(n) near (hx, hy), hx and hy already moved to
 * pixel centres, for normal n in cell c (ix, iy): the nearest painted
 * pixel of n's own normals (*q, *bd its squared distance), or, of none,
 * of the nearest ring of cells around it (up to LB_EXMAP_NEAR_CELLS)
 * that has any, so that a part keeps its own painting where the grid is
 * sparse; none: the nearest filled cell's. */
static void
near_fine(const lb_exmap *m, uint32_t c, int ix, int iy, float hx, float hy,
	  float *bd, uint32_t *q)
{
	int G = m->G;

	*bd = INFINITY;
	*q = 0;
	if (m->cell_start[c + 1] > m->cell_start[c]) {
		nearest_in_cell(m, c, hx, hy, bd, q);
		if (*bd == INFINITY)	/* (hx, hy) not finite */
			*q = m->place[c];
		return;
	}
	*q = m->place[c];
	for (int r = 1; r <= LB_EXMAP_NEAR_CELLS && *bd == INFINITY; r++)
		for (int dy = -r; dy <= r; dy++)
			for (int dx = -r; dx <= r; dx++) {
				int x = ix + dx, y = iy + dy;

				if ((abs(dx) == r || abs(dy) == r) &&
				    x >= 0 && x < G && y >= 0 && y < G)
					nearest_in_cell(m, (uint32_t)y * (uint32_t)G +
							(uint32_t)x, hx, hy, bd, q);
			}
	if (*bd == INFINITY)
		nearest_in_cell(m, m->from[c], hx, hy, bd, q);
}

/* Whether a first stage's pixel *bd (squared) away is beyond the reach. */
static inline int
beyond_reach(const lb_exmap *m, float bd)
{
	return bd > m->reach * m->reach && m->reach > 0.0f;
}

/* place(n) near (hx, hy) for normal n in cell c (ix, iy) at lit-sphere
 * coordinates (gu, gv): see exmap.h. */
static void
place_near_cell(const lb_exmap *m, uint32_t c, float gu, float gv, int ix,
		int iy, float hx, float hy, float *u, float *v)
{
	float bd;
	uint32_t q;

	hx -= 0.5f;
	hy -= 0.5f;
	near_fine(m, c, ix, iy, hx, hy, &bd, &q);
	if (beyond_reach(m, bd))
		reach_coarse(m, c, hx, hy, &bd, &q);
	lb_exmap_subcell(m, q, gu, gv, ix, iy, u, v);
}

void
lb_exmap_place_near(const lb_exmap *m, const float *n, float hx, float hy,
		    float *u, float *v)
{
	float gu, gv;
	int ix, iy;

	lb_litsphere_uv(n, m->G, m->G, &gu, &gv);
	ix = lb_pixel_index(gu, m->G);
	iy = lb_pixel_index(gv, m->G);
	place_near_cell(m, (uint32_t)iy * (uint32_t)m->G + (uint32_t)ix, gu, gv,
			ix, iy, hx, hy, u, v);
}

/* The lookups of a batch, in blocks of NEAR_BLOCK, each stage over the
 * whole block with the next stage's first reads fetched ahead, so that
 * the block's memory reads overlap instead of waiting one by one (the
 * grid and its pixel lists are far bigger than the caches): the cells,
 * their starts, their first pixels; the first stage (near_fine); for
 * those beyond the reach, their coarse cell's row start and the middle
 * of that row's pixels; the reach. */
#define NEAR_BLOCK 32

void
lb_exmap_place_near_n(const lb_exmap *m, size_t count, const float *n,
		      const float *h, float *uv)
{
	float gu[NEAR_BLOCK], gv[NEAR_BLOCK], hx[NEAR_BLOCK], hy[NEAR_BLOCK];
	float bd[NEAR_BLOCK];
	int ix[NEAR_BLOCK], iy[NEAR_BLOCK];
	uint32_t c[NEAR_BLOCK], q[NEAR_BLOCK];
	const uint32_t *rs[NEAR_BLOCK];

	for (size_t b = 0; b < count; b += NEAR_BLOCK) {
		size_t nb = count - b < NEAR_BLOCK ? count - b : NEAR_BLOCK;

		for (size_t k = 0; k < nb; k++) {
			lb_litsphere_uv(n + (b + k) * 3, m->G, m->G, gu + k, gv + k);
			ix[k] = lb_pixel_index(gu[k], m->G);
			iy[k] = lb_pixel_index(gv[k], m->G);
			c[k] = (uint32_t)iy[k] * (uint32_t)m->G + (uint32_t)ix[k];
			hx[k] = h[(b + k) * 2] - 0.5f;
			hy[k] = h[(b + k) * 2 + 1] - 0.5f;
			__builtin_prefetch(m->cell_start + c[k]);
		}
		for (size_t k = 0; k < nb; k++)
			__builtin_prefetch(m->cell_xy + (size_t)m->cell_start[c[k]] * 2);
		for (size_t k = 0; k < nb; k++) {
			near_fine(m, c[k], ix[k], iy[k], hx[k], hy[k], bd + k, q + k);
			rs[k] = NULL;
			if (beyond_reach(m, bd[k])) {
				rs[k] = m->run_start + coarse_of(m, c[k]);
				__builtin_prefetch(rs[k]);
			}
		}
		for (size_t k = 0; k < nb; k++)
			if (rs[k] != NULL)
				__builtin_prefetch(m->run + (size_t)rs[k][0] * 2);
		for (size_t k = 0; k < nb; k++) {
			if (beyond_reach(m, bd[k]))
				reach_coarse(m, c[k], hx[k], hy[k], bd + k, q + k);
			lb_exmap_subcell(m, q[k], gu[k], gv[k], ix[k], iy[k],
					 uv + (b + k) * 2, uv + (b + k) * 2 + 1);
		}
	}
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
	float *lev[32] = { 0 }, *tf = malloc(sizeof(float) * (size_t)G);
	int *t0 = malloc(sizeof(int) * 2 * (size_t)G), *t1 = t0 + G;
	int rc = -1;

	if (tf == NULL || t0 == NULL) {
		lb_error_nomem(err, "push-pull");
		goto out;
	}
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

				/* the taps inside the finer level */
				int j0 = Y == 0 ? 1 : 0, i0 = X == 0 ? 1 : 0;
				int j1 = 2 * Y + 2 < f ? 4 : f - 2 * Y + 1;
				int i1 = 2 * X + 2 < f ? 4 : f - 2 * X + 1;

				for (int j = j0; j < j1; j++) {
					const float *a = lev[l - 1] +
						((size_t)(2 * Y - 1 + j) * f + (size_t)(2 * X - 1 + i0)) * 4;

					for (int i = i0; i < i1; i++, a += 4) {
						float k = k4[i] * k4[j];

						for (int c = 0; c < 4; c++)
							b[c] += k * a[c];
					}
				}
			}
	}
	/* push: every level's sums become colours, coarsest first; the
	 * coarser level read bilinear at each cell's centre, the columns'
	 * and rows' taps the same along a row and a column */
	for (int l = nlev - 1; l >= 0; l--) {
		int s = sides[l];

		for (int x = 0; x < s && l + 1 < nlev; x++) {
			int cs = sides[l + 1];
			float cx = ((float)x + 0.5f) * 0.5f - 0.5f;
			int x0 = (int)floorf(cx);

			tf[x] = cx - (float)x0;
			t1[x] = x0 + 1 >= cs ? cs - 1 : x0 + 1;
			t0[x] = x0 < 0 ? 0 : x0;
		}
		for (int y = 0; y < s; y++) {
			const float *L0 = NULL, *L1 = NULL;
			float fy = 0.0f;

			if (l + 1 < nlev) {
				int cs = sides[l + 1];
				float cy = ((float)y + 0.5f) * 0.5f - 0.5f;
				int y0 = (int)floorf(cy), y1 = y0 + 1;

				fy = cy - (float)y0;
				y0 = y0 < 0 ? 0 : y0;
				y1 = y1 >= cs ? cs - 1 : y1;
				L0 = lev[l + 1] + (size_t)y0 * cs * 4;
				L1 = lev[l + 1] + (size_t)y1 * cs * 4;
			}
			for (int x = 0; x < s; x++) {
				float *a = lev[l] + ((size_t)y * s + x) * 4;
				float wgt = a[3], own[3] = { 0, 0, 0 }, up[3] = { 0, 0, 0 };
				float k;

				if (wgt > 0.0f)
					for (int c = 0; c < 3; c++)
						own[c] = a[c] / wgt;
				if (L0 != NULL) {
					float fx = tf[x];
					size_t i0 = (size_t)t0[x] * 4, i1 = (size_t)t1[x] * 4;

					for (int c = 0; c < 3; c++) {
						float t = L0[i0 + c] * (1 - fx) + L0[i1 + c] * fx;
						float b = L1[i0 + c] * (1 - fx) + L1[i1 + c] * fx;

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
	}
	for (size_t i = 0; i < (size_t)G * G; i++)
		for (int c = 0; c < 3; c++)
			out[i * 3 + c] = lev[0][i * 4 + c];
	rc = 0;
out:
	for (int l = 0; l < nlev; l++)
		free(lev[l]);
	free(tf);
	free(t0);
	return rc;
}

/* A bilinear tap on the grid: the two cells and the weight of the
 * second. */
typedef struct exmap_tap {
	int i0, i1;
	float f;
} exmap_tap;

/* The tap of lit-sphere coordinate n (x: -1 left .. 1 right; y, `row`:
 * 1 top .. -1 bottom) on a G-cell side. */
static inline void
grid_tap(float n, int row, int G, exmap_tap *t)
{
	float g = row ? (1.0f - n) * 0.5f * (float)G - 0.5f
		      : (n + 1.0f) * 0.5f * (float)G - 0.5f;
	int i0 = (int)floorf(g), i1 = i0 + 1;

	t->f = g - (float)i0;
	t->i0 = i0 < 0 ? 0 : i0 >= G ? G - 1 : i0;
	t->i1 = i1 < 0 ? 0 : i1 >= G ? G - 1 : i1;
}

/* Grid row r read at the w columns' taps (3 floats each), in one of the
 * two slots of hrow (of[]: the row each holds), made when not there. */
static const float *
grid_row(const float *grid, int G, const exmap_tap *tap, int w, int r,
	 float *hrow, int of[2])
{
	const float *g = grid + (size_t)r * G * 3;
	int slot;
	float *o;

	if (of[0] == r)
		return hrow;
	if (of[1] == r)
		return hrow + (size_t)w * 3;
	/* the slot not holding the row below r (the output goes down) */
	slot = of[0] > of[1] ? 1 : 0;
	of[slot] = r;
	o = hrow + (size_t)slot * w * 3;
	for (int x = 0; x < w; x++) {
		const float *a = g + (size_t)tap[x].i0 * 3, *b = g + (size_t)tap[x].i1 * 3;

		for (int c = 0; c < 3; c++)
			o[x * 3 + c] = a[c] + (b[c] - a[c]) * tap[x].f;
	}
	return o;
}

lb_image *
lb_exmap_sphere(const lb_exmap *m, const lb_image *img, double sigma,
		const lb_cancel *stop, lb_error *err)
{
	int G = m->G;
	size_t npx = (size_t)m->w * m->h, ncell = (size_t)G * G;
	float *sum = calloc(ncell * 4, sizeof(float)), *grid;
	lb_image *gimg = lb_image_new(G, G, 3, err), *out = NULL;
	exmap_tap *tap = NULL;
	float *hrow = NULL;
	int hrow_of[2] = { -1, -1 };

	if (gimg == NULL)
		goto out;
	grid = gimg->px;
	if (sum == NULL) {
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
	/* off the disc: the nearest filled cell, as the rim fill */
	for (int y = 0; y < G; y++)
		for (int x = 0; x < G; x++) {
			size_t c = (size_t)y * G + x, f = m->from[c];
			float nx = ((float)x + 0.5f) / (float)G * 2.0f - 1.0f;
			float ny = 1.0f - ((float)y + 0.5f) / (float)G * 2.0f;

			if (sum[c * 4 + 3] > 0.0f || nx * nx + ny * ny <= 1.0f)
				continue;
			for (int k = 0; k < 3; k++)
				grid[c * 3 + k] = sum[f * 4 + k] / sum[f * 4 + 3];
		}
	if (sigma > 0.0 && lb_separation_blur(gimg, sigma, stop, err) < 0)
		goto out;
	if ((out = lb_image_new(m->w, m->h, 3, err)) == NULL)
		goto out;
	/* inside the disc a pixel's taps are its column's and its row's: the
	 * grid's rows read along the columns' taps once (hrow, the two the
	 * output row needs), then blended down; off the disc the rim's */
	tap = malloc(sizeof(*tap) * (size_t)(m->w + m->h));
	hrow = malloc(sizeof(float) * 6 * (size_t)m->w);
	if (tap == NULL || hrow == NULL) {
		lb_error_nomem(err, "virtual lit sphere");
		lb_image_free(out);
		out = NULL;
		goto out;
	}
	for (int x = 0; x < m->w; x++)
		grid_tap(((float)x + 0.5f) / (float)m->w * 2.0f - 1.0f, 0, G, tap + x);
	for (int y = 0; y < m->h; y++)
		grid_tap(1.0f - ((float)y + 0.5f) / (float)m->h * 2.0f, 1, G,
			 tap + m->w + y);
	for (int y = 0; y < m->h; y++) {
		const exmap_tap *ty = tap + m->w + y;
		float ny = 1.0f - ((float)y + 0.5f) / (float)m->h * 2.0f;
		float *o = out->px + (size_t)y * m->w * 3;
		const float *h0, *h1;
		const size_t n3 = (size_t)m->w * 3;

		h0 = grid_row(grid, G, tap, m->w, ty->i0, hrow, hrow_of);
		h1 = grid_row(grid, G, tap, m->w, ty->i1, hrow, hrow_of);
		for (size_t k = 0; k < n3; k++)
			o[k] = h0[k] + (h1[k] - h0[k]) * ty->f;
		for (int x = 0; x < m->w; x++) {
			float nx = ((float)x + 0.5f) / (float)m->w * 2.0f - 1.0f;
			exmap_tap cx, cy;
			const float *g00, *g01, *g10, *g11;
			float sc;

			if (!(nx * nx + ny * ny > 1.0f))
				continue;
			sc = 1.0f / sqrtf(nx * nx + ny * ny);
			grid_tap(nx * sc, 0, G, &cx);
			grid_tap(ny * sc, 1, G, &cy);
			g00 = grid + ((size_t)cy.i0 * G + cx.i0) * 3;
			g01 = grid + ((size_t)cy.i0 * G + cx.i1) * 3;
			g10 = grid + ((size_t)cy.i1 * G + cx.i0) * 3;
			g11 = grid + ((size_t)cy.i1 * G + cx.i1) * 3;
			for (int c = 0; c < 3; c++) {
				float t = g00[c] + (g01[c] - g00[c]) * cx.f;
				float bo = g10[c] + (g11[c] - g10[c]) * cx.f;

				o[x * 3 + c] = t + (bo - t) * cy.f;
			}
		}
	}
out:
	free(sum);
	free(tap);
	free(hrow);
	lb_image_free(gimg);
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
lb_coverage_sphere(const lb_guide *exn, int size, lb_error *err)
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
