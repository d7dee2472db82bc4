/* The clustering of the detail transfer: exact assignment, determinism,
 * quality, rotation equivariance, and the posterize k-means. */
#include "testutil.h"

#include "core/kmeans.h"
#include "core/kmeans_test.h"
#include "core/lighting.h"
#include "core/sample.h"

static double
feat_d2(const lb_guide *g, const float *n, const lb_clustering *c, uint32_t p,
	int l, double s)
{
	const float *v = n + (size_t)p * 3;
	double a = 0.5 * (v[0] - c->nc[l * 3]), b = 0.5 * (v[1] - c->nc[l * 3 + 1]);
	double e = 0.5 * (v[2] - c->nc[l * 3 + 2]);
	double x = s * ((double)(p % (uint32_t)g->w) + 0.5 - c->qc[l * 2]);
	double y = s * ((double)(p / (uint32_t)g->w) + 0.5 - c->qc[l * 2 + 1]);

	return a * a + b * b + e * e + x * x + y * y;
}

/* centres are the means of their members; every cluster has members;
 * background is -1 */
static void
test_centres_are_means(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(96, 80);
	lb_clustering *c = lb_cluster(g, g->n, 30, 4.0, NULL, NULL, NULL);
	double *acc = calloc(30 * 6, sizeof(double));

	assert_non_null(c);
	assert_int_equal(c->k, 30);
	for (size_t i = 0; i < 96 * 80; i++) {
		int l = c->labels[i];

		if (g->alpha[i] == 0.0f) {
			assert_int_equal(l, -1);
			continue;
		}
		assert_true(l >= 0 && l < c->k);
		acc[l * 6 + 0] += g->n[i * 3];
		acc[l * 6 + 1] += g->n[i * 3 + 1];
		acc[l * 6 + 2] += g->n[i * 3 + 2];
		acc[l * 6 + 3] += (double)(i % 96) + 0.5;
		acc[l * 6 + 4] += (double)(i / 96) + 0.5;
		acc[l * 6 + 5] += 1;
	}
	for (int l = 0; l < c->k; l++) {
		assert_true(acc[l * 6 + 5] == c->count[l] && c->count[l] > 0);
		tu_assert_near(c->nc[l * 3], acc[l * 6] / acc[l * 6 + 5], 1e-6);
		tu_assert_near(c->nc[l * 3 + 2], acc[l * 6 + 2] / acc[l * 6 + 5], 1e-6);
		tu_assert_near(c->qc[l * 2], acc[l * 6 + 3] / acc[l * 6 + 5], 1e-4);
		tu_assert_near(c->qc[l * 2 + 1], acc[l * 6 + 4] / acc[l * 6 + 5], 1e-4);
	}
	free(acc);
	lb_clustering_free(c);
	lb_guide_free(g);
}

/* the pruned assignment is exact: in the converged reference run every
 * pixel's label is its nearest centre by a brute-force scan (k = 100: the
 * candidate sets span several words) */
static void
test_exact_is_lloyd_fixed_point(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(120, 100);
	lb_kmeans_opts o = { .exact = 1 };
	double s = 4.0 / sqrt(120.0 * 100.0);
	int ks[] = { 40, 100 };

	for (int i = 0; i < 2; i++) {
		lb_clustering *c = lb_cluster(g, g->n, ks[i], 4.0, NULL, &o, NULL);
		uint32_t wrong = 0;

		assert_non_null(c);
		for (uint32_t j = 0; j < g->nfg; j++) {
			uint32_t p = g->fg[j];
			int best = 0;
			double bd = 1e30;

			for (int l = 0; l < c->k; l++) {
				double d = feat_d2(g, g->n, c, p, l, s);

				if (d < bd) {
					bd = d;
					best = l;
				}
			}
			/* allow float-rounding ties */
			if (best != c->labels[p] &&
			    feat_d2(g, g->n, c, p, c->labels[p], s) > bd + 1e-6)
				wrong++;
		}
		assert_int_equal(wrong, 0);
		lb_clustering_free(c);
	}
	lb_guide_free(g);
}

/* the fast schedule is within 3% of converged full-data Lloyd */
static void
test_fast_quality(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(256, 256);
	lb_kmeans_opts ex = { .exact = 1 };
	int ks[] = { 20, 200 };

	for (int i = 0; i < 2; i++) {
		lb_clustering *f = lb_cluster(g, g->n, ks[i], 4.0, NULL, NULL, NULL);
		lb_clustering *r = lb_cluster(g, g->n, ks[i], 4.0, NULL, &ex, NULL);
		double fi, ri;

		assert_non_null(f);
		assert_non_null(r);
		fi = lb_clustering_inertia(g, g->n, 4.0, f);
		ri = lb_clustering_inertia(g, g->n, 4.0, r);
		print_message("k=%d fast %.4f (%d it) exact %.4f (%d it)\n", ks[i],
			      fi, f->iterations, ri, r->iterations);
		assert_true(fi <= ri * 1.03);
		lb_clustering_free(f);
		lb_clustering_free(r);
	}
	lb_guide_free(g);
}

/* the AVX2 search, where the CPU has it, gives the bits of the SSE2 one:
 * same labels, centres and counts, fast schedule and reference */
static void
test_simd_paths_agree(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(256, 256);
	int ks[] = { 20, 200 };

	for (int i = 0; i < 4; i++) {
		lb_kmeans_opts wide = { .exact = i / 2 };
		lb_kmeans_opts sse2 = { .exact = i / 2, .sse2_only = 1 };
		lb_clustering *a = lb_cluster(g, g->n, ks[i % 2], 4.0, NULL, &wide, NULL);
		lb_clustering *b = lb_cluster(g, g->n, ks[i % 2], 4.0, NULL, &sse2, NULL);

		assert_non_null(a);
		assert_non_null(b);
		assert_int_equal(a->k, b->k);
		assert_int_equal(a->iterations, b->iterations);
		assert_memory_equal(a->labels, b->labels, 256 * 256 * sizeof(int32_t));
		assert_memory_equal(a->nc, b->nc, (size_t)a->k * 3 * sizeof(float));
		assert_memory_equal(a->qc, b->qc, (size_t)a->k * 2 * sizeof(float));
		assert_memory_equal(a->count, b->count, (size_t)a->k * sizeof(uint32_t));
		lb_clustering_free(a);
		lb_clustering_free(b);
	}
	lb_guide_free(g);
}

static void
test_deterministic_and_clamped(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(64, 64);
	lb_clustering *a = lb_cluster(g, g->n, 50, 4.0, NULL, NULL, NULL);
	lb_clustering *b = lb_cluster(g, g->n, 50, 4.0, NULL, NULL, NULL);
	lb_clustering *all = lb_cluster(g, g->n, 4096, 4.0, NULL, NULL, NULL);
	lb_clustering *one = lb_cluster(g, g->n, 1, 4.0, NULL, NULL, NULL);

	assert_memory_equal(a->labels, b->labels, 64 * 64 * sizeof(int32_t));
	assert_memory_equal(a->nc, b->nc, (size_t)a->k * 3 * sizeof(float));
	/* more clusters than pixels: one pixel each */
	assert_true(all->k <= (int)g->nfg && all->k > (int)g->nfg * 9 / 10);
	assert_int_equal(one->k, 1);
	lb_clustering_free(a);
	lb_clustering_free(b);
	lb_clustering_free(all);
	lb_clustering_free(one);
	lb_guide_free(g);
}

/* rotation equivariance: clustering R n gives the same labels, and its
 * mean normals are R times the mean normals of n */
static void
test_rotation_equivariance(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(160, 140);
	size_t npx = 160 * 140, same = 0;
	float *rn = calloc(npx * 3, sizeof(float));
	double R[9];
	lb_clustering *a, *b;

	lb_rotation(25, -40, R);
	lb_rotate_normals(R, g->n, rn, g->fg, g->nfg);
	a = lb_cluster(g, g->n, 60, 4.0, NULL, NULL, NULL);
	b = lb_cluster(g, rn, 60, 4.0, NULL, NULL, NULL);
	assert_int_equal(a->k, b->k);
	for (size_t i = 0; i < npx; i++)
		same += a->labels[i] == b->labels[i];
	assert_true(same >= npx - npx / 1000);
	for (int l = 0; l < a->k; l++) {
		const float *m = a->nc + l * 3;

		if (a->count[l] != b->count[l])
			continue;
		for (int r = 0; r < 3; r++)
			tu_assert_near(b->nc[l * 3 + r],
				       R[r * 3] * m[0] + R[r * 3 + 1] * m[1] + R[r * 3 + 2] * m[2],
				       1e-4);
	}
	lb_clustering_free(a);
	lb_clustering_free(b);
	free(rn);
	lb_guide_free(g);
}

/* wp = 0 clusters normals alone; the assignment is still exact */
static void
test_no_position_weight(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(60, 50);
	lb_kmeans_opts o = { .exact = 1 };
	lb_clustering *c = lb_cluster(g, g->n, 12, 0.0, NULL, &o, NULL);
	uint32_t wrong = 0;

	assert_non_null(c);
	assert_true(c->k > 1);
	for (uint32_t j = 0; j < g->nfg; j++) {
		uint32_t p = g->fg[j];
		double bd = 1e30;

		for (int l = 0; l < c->k; l++) {
			double d = feat_d2(g, g->n, c, p, l, 0.0);

			if (d < bd)
				bd = d;
		}
		if (feat_d2(g, g->n, c, p, c->labels[p], 0.0) > bd + 1e-6)
			wrong++;
	}
	assert_int_equal(wrong, 0);
	lb_clustering_free(c);
	lb_guide_free(g);
}

/* the grid over normal space that wp = 0 searches with gives the labels,
 * centres, counts and iterations of the search over every centre
 * (opts->index -1), bit for bit: the fast schedule and the reference,
 * the AVX2 and the SSE2 search, a bumpy map and the sample's character,
 * k from 1 (the grid forced on below the k it starts at) to more than
 * the map's pixels */
static void
expect_same(const lb_clustering *a, const lb_clustering *b, size_t npx)
{
	assert_non_null(a);
	assert_non_null(b);
	assert_int_equal(a->k, b->k);
	assert_int_equal(a->iterations, b->iterations);
	assert_memory_equal(a->labels, b->labels, npx * sizeof(int32_t));
	assert_memory_equal(a->nc, b->nc, (size_t)a->k * 3 * sizeof(float));
	assert_memory_equal(a->qc, b->qc, (size_t)a->k * 2 * sizeof(float));
	assert_memory_equal(a->count, b->count, (size_t)a->k * sizeof(uint32_t));
}

static void
test_normal_index_is_exact(void **state)
{
	(void)state;
	lb_image *img = lb_sample_normals(192, 192, 25.0, NULL);
	lb_guide *maps[2] = { tu_bumpy_guide(150, 130), lb_guide_from_image(img, 0, NULL) };
	int ks[] = { 1, 6, 40, 250, 1500, 4096 };

	assert_non_null(maps[1]);
	for (int mi = 0; mi < 2; mi++) {
		const lb_guide *g = maps[mi];
		size_t npx = (size_t)g->w * g->h;

		for (size_t i = 0; i < sizeof ks / sizeof ks[0]; i++)
			for (int v = 0; v < 3; v++) {
				/* the fast schedule, its SSE2 search, the reference
				 * (fewer iterations at the larger k) */
				lb_kmeans_opts idx = { .exact = v == 2, .sse2_only = v == 1,
						       .index = 1 };
				lb_kmeans_opts ref = idx;
				lb_clustering *a, *b;

				if (v == 2 && ks[i] > 250)
					idx.max_iter = 30;
				ref = idx;
				ref.index = -1;
				a = lb_cluster(g, g->n, ks[i], 0.0, NULL, &idx, NULL);
				b = lb_cluster(g, g->n, ks[i], 0.0, NULL, &ref, NULL);
				expect_same(a, b, npx);
				lb_clustering_free(a);
				lb_clustering_free(b);
			}
	}
	lb_guide_free(maps[0]);
	lb_guide_free(maps[1]);
	lb_image_free(img);
}

static void
test_no_foreground(void **state)
{
	(void)state;
	lb_guide *g = lb_guide_new(8, 8, NULL);
	lb_error err;

	lb_guide_index(g);
	assert_null(lb_cluster(g, g->n, 5, 4.0, NULL, NULL, &err));
	assert_non_null(strstr(err.msg, "no foreground"));
	lb_guide_free(g);
}

/* posterize k-means: K flat normals, deterministic in the seed */
/* Of the pixels covered in both, the share whose cluster in b is the one
 * their cluster in a became: each cluster of b matched to the cluster of a
 * that most of its pixels came from. from[i] is the pixel of a that shows
 * what b's pixel i shows, or -1. */
static double
kept_share(const lb_clustering *a, const lb_clustering *b, const int32_t *from)
{
	uint32_t *votes = calloc((size_t)a->k * b->k, sizeof(uint32_t));
	double kept = 0.0, both = 0.0;

	assert_non_null(votes);
	for (size_t i = 0; i < (size_t)b->w * b->h; i++) {
		int la = from[i] >= 0 ? a->labels[from[i]] : -1, lb = b->labels[i];

		if (la >= 0 && lb >= 0)
			votes[(size_t)lb * a->k + la]++;
	}
	for (int l = 0; l < b->k; l++) {
		uint32_t best = 0, all = 0;

		for (int m = 0; m < a->k; m++) {
			uint32_t v = votes[(size_t)l * a->k + m];

			best = v > best ? v : best;
			all += v;
		}
		kept += best;
		both += all;
	}
	free(votes);
	return kept / both;
}

/* from[] of kept_share for a figure moved dx pixels right. */
static int32_t *
moved_by(int w, int h, int dx)
{
	int32_t *from = malloc(sizeof(int32_t) * (size_t)w * h);

	assert_non_null(from);
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++)
			from[(size_t)y * w + x] = x >= dx ? y * w + x - dx : -1;
	return from;
}

/* Consecutive frames of a view transition: the view turns by half a
 * degree and the figure reveals a sliver of silhouette (then also moves a
 * pixel). The seeds stay where they were on the screen, so the clustering
 * moves little: >= 93 % of the pixels keep their cluster (seeds at
 * foreground ranks all shift with the sliver's extra pixels: 90.6 % here,
 * about 75-80 % on the benchmark's golem frames). A one-pixel move keeps
 * less (74 %; 67 % with the rank seeds): the seeds do not follow it. */
static void
test_coherent_under_small_change(void **state)
{
	(void)state;
	const int W = 256, H = 224;
	lb_guide *a = tu_turned_figure(W, H, 0.0, 0, 0);
	lb_guide *b = tu_turned_figure(W, H, 0.5, 0, 1);
	lb_guide *c = tu_turned_figure(W, H, 0.5, 1, 1);
	lb_clustering *ca = lb_cluster(a, a->n, 24, 4.0, NULL, NULL, NULL);
	lb_clustering *cb = lb_cluster(b, b->n, 24, 4.0, NULL, NULL, NULL);
	lb_clustering *cc = lb_cluster(c, c->n, 24, 4.0, NULL, NULL, NULL);
	double kb, kc;

	assert_non_null(ca);
	assert_non_null(cb);
	assert_non_null(cc);
	assert_true(b->nfg > a->nfg);
	int32_t *still = moved_by(W, H, 0), *moved = moved_by(W, H, 1);

	kb = kept_share(ca, cb, still);
	kc = kept_share(ca, cc, moved);
	free(still);
	free(moved);
	print_message("kept their cluster: %.2f %% (turn + sliver), %.2f %% (and a 1-pixel move)\n",
		      100 * kb, 100 * kc);
	assert_true(kb >= 0.93);
	assert_true(kc >= 0.70);
	lb_clustering_free(ca);
	lb_clustering_free(cb);
	lb_clustering_free(cc);
	lb_guide_free(a);
	lb_guide_free(b);
	lb_guide_free(c);
}

/* The guide of normal map img with position pass pos; both freed. */
static lb_guide *
guide_with_position(lb_image *img, lb_image *pos)
{
	lb_guide *g = lb_guide_from_image(img, 0, NULL);

	assert_non_null(g);
	assert_int_equal(lb_guide_set_position(g, pos, NULL), 0);
	lb_image_free(img);
	lb_image_free(pos);
	return g;
}

/* A sphere of radius 0.8 (of the half-width) seen along a view turned by
 * `yaw` degrees about y, orthographic, with its surface positions (world
 * space: the view point turned back) as the position pass. */
static lb_guide *
turned_sphere(int W, double yaw, int dx)
{
	lb_image *img = lb_image_new(W, W, 4, NULL), *pos = lb_image_new(W, W, 4, NULL);
	double c = cos(yaw * M_PI / 180), s = sin(yaw * M_PI / 180);

	assert_non_null(img);
	assert_non_null(pos);
	for (int y = 0; y < W; y++)
		for (int x = 0; x < W; x++) {
			double u = ((x - dx + 0.5) / W * 2 - 1) / 0.8, v = (1 - (y + 0.5) / W * 2) / 0.8;
			double d2 = u * u + v * v, z;
			float *p = img->px + ((size_t)y * W + x) * 4, *q = pos->px + ((size_t)y * W + x) * 4;

			if (d2 >= 1)
				continue;
			z = sqrt(1 - d2);
			p[0] = (float)(u * 0.5 + 0.5);
			p[1] = (float)(v * 0.5 + 0.5);
			p[2] = (float)(z * 0.5 + 0.5);
			p[3] = 1.0f;
			/* world = the view point turned back by -yaw about y */
			q[0] = (float)(c * u + s * z);
			q[1] = (float)v;
			q[2] = (float)(-s * u + c * z);
			q[3] = 1.0f;
		}
	return guide_with_position(img, pos);
}

/* Frames a and b clustered both ways, k = 40: on the surface (in a's
 * grid) and on the screen. */
typedef struct both_ways {
	lb_surface_grid grid;
	lb_clustering *ca, *cb;	/* surface */
	lb_clustering *sa, *sb;	/* screen */
} both_ways;

static void
cluster_both_ways(const lb_guide *a, const lb_guide *b, both_ways *t)
{
	assert_int_equal(lb_surface_grid_fit(a, 40, &t->grid, NULL), 0);
	t->ca = lb_cluster_surface(a, a->n, &t->grid, 40, 4.0, NULL, NULL);
	t->cb = lb_cluster_surface(b, b->n, &t->grid, 40, 4.0, NULL, NULL);
	t->sa = lb_cluster(a, a->n, 40, 4.0, NULL, NULL, NULL);
	t->sb = lb_cluster(b, b->n, 40, 4.0, NULL, NULL, NULL);
	assert_non_null(t->ca);
	assert_non_null(t->cb);
	assert_non_null(t->sa);
	assert_non_null(t->sb);
}

static void
both_ways_free(both_ways *t)
{
	lb_clustering_free(t->ca);
	lb_clustering_free(t->cb);
	lb_clustering_free(t->sa);
	lb_clustering_free(t->sb);
	lb_surface_grid_release(&t->grid);
}

/* With a position pass the clusters stick to the surface: as the view
 * turns by 5 degrees, >= 90 % of the surface points seen in both frames
 * keep their cluster (matched by overlap, points found by their
 * position; 97 % when written), where the screen clustering keeps < 85 %
 * (77 %: its clusters stay on the screen while the surface moves by up
 * to 7 pixels); every cluster has orthonormal tangent axes, and those
 * of a cube that frame 0 shows are frame 0's. */
static void
test_surface_clusters_stick(void **state)
{
	(void)state;
	const int W = 200;
	lb_guide *a = turned_sphere(W, 0.0, 0), *b = turned_sphere(W, 5.0, 0);
	both_ways t;
	const lb_clustering *ca, *cb;
	double kept[2];
	int32_t *from;

	cluster_both_ways(a, b, &t);
	assert_true(t.grid.side > 0.0f && t.grid.ppu > 0.0f);
	ca = t.ca;
	cb = t.cb;
	assert_true(ca->k >= 20 && ca->k <= 80);
	for (int c = 0; c < ca->k; c++) {
		const float *ax = ca->tb + c * 6;

		tu_assert_near(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2], 1.0, 1e-4);
		tu_assert_near(ax[0] * ax[3] + ax[1] * ax[4] + ax[2] * ax[5], 0.0, 1e-4);
	}
	/* a cube both frames show keeps frame 0's axes: its texture does
	 * not turn with the view */
	{
		int same = 0;

		for (int c = 0; c < cb->k; c++)
			for (int d = 0; d < ca->k; d++)
				if (memcmp(cb->pc + c * 3, ca->pc + d * 3, sizeof(float) * 3) == 0) {
					assert_memory_equal(cb->tb + c * 6, ca->tb + d * 6,
							    sizeof(float) * 6);
					same++;
				}
		assert_true(same >= ca->k / 2);
	}
	/* b's pixel -> its world point -> a's pixel showing it */
	from = malloc(sizeof(int32_t) * (size_t)W * W);
	assert_non_null(from);
	for (size_t i = 0; i < (size_t)W * W; i++) {
		const float *q = b->pos + i * 3;
		int xa = (int)floor((q[0] * 0.8 + 1) / 2 * W);
		int ya = (int)floor((1 - q[1] * 0.8) / 2 * W);

		/* near a's rim (q.z small) the match is unsure: skip */
		from[i] = b->alpha[i] > 0 && q[2] >= 0.2f && xa >= 0 && ya >= 0 &&
			  xa < W && ya < W ? ya * W + xa : -1;
	}
	kept[0] = kept_share(ca, cb, from);
	kept[1] = kept_share(t.sa, t.sb, from);
	free(from);
	print_message("surface points that kept their cluster: %.1f %% (surface), %.1f %% (screen)\n",
		      100 * kept[0], 100 * kept[1]);
	assert_true(kept[0] >= 0.90);
	assert_true(kept[1] < 0.85);
	both_ways_free(&t);
	lb_guide_free(a);
	lb_guide_free(b);
}

/* The example, a one-pixel move of the figure, with a position
 * pass that moves with it (object space): the surface clusters move with
 * the figure, >= 99 % of the pixels keep their cluster (100 % when
 * written: the features of a pixel and of its moved twin are equal).
 * The screen clusters' seeds stay on the screen and keep fewer: 97 % on
 * this smooth sphere, 74 % on test_coherent_under_small_change's
 * figure. */
static void
test_surface_clusters_follow_a_move(void **state)
{
	(void)state;
	const int W = 200;
	lb_guide *a = turned_sphere(W, 0.0, 0), *b = turned_sphere(W, 0.0, 1);
	both_ways t;
	int32_t *moved = moved_by(W, W, 1);
	double kept[2];

	cluster_both_ways(a, b, &t);
	kept[0] = kept_share(t.ca, t.cb, moved);
	kept[1] = kept_share(t.sa, t.sb, moved);
	print_message("after a 1-pixel move, kept their cluster: %.1f %% (surface), %.1f %% (screen)\n",
		      100 * kept[0], 100 * kept[1]);
	assert_true(kept[0] >= 0.99);
	assert_true(kept[0] > kept[1]);
	free(moved);
	both_ways_free(&t);
	lb_guide_free(a);
	lb_guide_free(b);
}

/* The surface clustering's SIMD assignment (AVX2 where the CPU has it,
 * and SSE2) gives the scalar reference's bits: labels, counts, centres,
 * texture origins and axes, on spheres turned away from the frame the
 * grid was fitted to (so some cubes have no centre around them and test
 * every centre), at two k and wp, one step and Lloyd to the end. */
static void
same_clustering(const lb_clustering *a, const lb_clustering *b)
{
	assert_non_null(a);
	assert_non_null(b);
	assert_int_equal(a->k, b->k);
	assert_int_equal(a->iterations, b->iterations);
	assert_memory_equal(a->labels, b->labels, (size_t)a->w * a->h * sizeof(int32_t));
	assert_memory_equal(a->count, b->count, (size_t)a->k * sizeof(uint32_t));
	assert_memory_equal(a->nc, b->nc, (size_t)a->k * 3 * sizeof(float));
	assert_memory_equal(a->qc, b->qc, (size_t)a->k * 2 * sizeof(float));
	assert_memory_equal(a->pc, b->pc, (size_t)a->k * 3 * sizeof(float));
	assert_memory_equal(a->tb, b->tb, (size_t)a->k * 6 * sizeof(float));
}

static void
test_surface_simd_paths_agree(void **state)
{
	(void)state;
	const int W = 160;
	lb_guide *g0 = turned_sphere(W, 0.0, 0);
	double yaw[] = { 0.0, 35.0, 90.0 };
	int ks[] = { 40, 200 };
	double wps[] = { 4.0, 1.0 };

	for (int y = 0; y < 3; y++) {
		lb_guide *g = turned_sphere(W, yaw[y], 3 * y);

		for (int i = 0; i < 4; i++) {
			lb_surface_grid grid;
			int exact = y == 1 && i == 0;
			lb_kmeans_opts ref = { .scalar = 1, .exact = exact, .max_iter = 4 };
			lb_kmeans_opts sse2 = { .sse2_only = 1, .exact = exact, .max_iter = 4 };
			lb_kmeans_opts best = { .exact = exact, .max_iter = 4 };
			lb_clustering *a, *b, *c;

			assert_int_equal(lb_surface_grid_fit(g0, ks[i % 2], &grid, NULL), 0);
			a = lb_cluster_surface(g, g->n, &grid, ks[i % 2], wps[i / 2], &ref, NULL);
			b = lb_cluster_surface(g, g->n, &grid, ks[i % 2], wps[i / 2], &sse2, NULL);
			c = lb_cluster_surface(g, g->n, &grid, ks[i % 2], wps[i / 2], &best, NULL);
			same_clustering(a, b);
			same_clustering(a, c);
			assert_true(a->k > 1);
			lb_clustering_free(a);
			lb_clustering_free(b);
			lb_clustering_free(c);
			lb_surface_grid_release(&grid);
		}
		lb_guide_free(g);
	}
	lb_guide_free(g0);
}

/* A strip bent by `phi` radians along its length s in -1..1 (width t in
 * -0.3..0.3), seen orthographically from +z: world point (sin(phi s) /
 * phi, t, (cos(phi s) - 1) / phi), normal (sin(phi s), 0, cos(phi s)).
 * Its position pass: POS_WORLD, the world point; POS_REST, the point at
 * the rest bend STRIP_REST (the undeformed coordinates, the same in
 * every frame); POS_UV, (s, t, 0) scaled to 0..1 (flat). */
#define STRIP_REST 0.5
enum { POS_WORLD, POS_REST, POS_UV };

static void
strip_point(double phi, double s, double t, double q[3])
{
	q[0] = sin(phi * s) / phi;
	q[1] = t;
	q[2] = (cos(phi * s) - 1) / phi;
}

/* the pixel (of W x H) that shows strip point (s, t) bent by phi */
static int
strip_pixel(int W, int H, double phi, double s, double t)
{
	double q[3];
	int x, y;

	strip_point(phi, s, t, q);
	x = (int)floor((q[0] / 1.1 * 0.5 + 0.5) * W);
	y = (int)floor((0.5 - q[1] / 0.4 * 0.5) * H);
	return x >= 0 && y >= 0 && x < W && y < H ? y * W + x : -1;
}

static lb_guide *
bent_strip(int W, int H, double phi, int kind)
{
	lb_image *img = lb_image_new(W, H, 4, NULL), *pos = lb_image_new(W, H, 4, NULL);

	assert_non_null(img);
	assert_non_null(pos);
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++) {
			double wx = ((x + 0.5) / W * 2 - 1) * 1.1;
			double t = (0.5 - (y + 0.5) / H) * 2 * 0.4, s, q[3];
			float *p = img->px + ((size_t)y * W + x) * 4;
			float *o = pos->px + ((size_t)y * W + x) * 4;

			if (fabs(wx * phi) >= 1 || fabs(t) > 0.3)
				continue;
			s = asin(wx * phi) / phi;
			if (fabs(s) > 1)
				continue;
			p[0] = (float)(sin(phi * s) * 0.5 + 0.5);
			p[1] = 0.5f;
			p[2] = (float)(cos(phi * s) * 0.5 + 0.5);
			p[3] = 1.0f;
			if (kind == POS_UV) {
				q[0] = s * 0.5 + 0.5;
				q[1] = t / 0.6 + 0.5;
				q[2] = 0;
			} else {
				strip_point(kind == POS_REST ? STRIP_REST : phi, s, t, q);
			}
			for (int d = 0; d < 3; d++)
				o[d] = (float)q[d];
			o[3] = 1.0f;
		}
	return guide_with_position(img, pos);
}

/* from[] of kept_share: frame b's pixel (bent by phi) -> frame 0's pixel
 * (bent by STRIP_REST) showing the same strip point. */
static int32_t *
strip_from(int W, int H, double phi)
{
	int32_t *from = malloc(sizeof(int32_t) * (size_t)W * H);

	assert_non_null(from);
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++) {
			double wx = ((x + 0.5) / W * 2 - 1) * 1.1;
			double t = (0.5 - (y + 0.5) / H) * 2 * 0.4, s;

			from[(size_t)y * W + x] = -1;
			if (fabs(wx * phi) >= 1 || fabs(t) > 0.3)
				continue;
			s = asin(wx * phi) / phi;
			if (fabs(s) <= 1)
				from[(size_t)y * W + x] = strip_pixel(W, H, STRIP_REST, s, t);
		}
	return from;
}

/* The share of frame 0's clusters kept in the frames bent by 0.9 and
 * 1.3 radians (the lower of the two), positions of `kind`; k = 40 on
 * the grid fitted to frame 0. */
static double
strip_kept(int kind, int *k0)
{
	const int W = 200, H = 80;
	const double phis[] = { 0.9, 1.3 };
	lb_guide *a = bent_strip(W, H, STRIP_REST, kind);
	lb_surface_grid grid;
	lb_clustering *ca;
	double worst = 1.0;

	assert_int_equal(lb_surface_grid_fit(a, 40, &grid, NULL), 0);
	assert_true(grid.side > 0.0f && isfinite(grid.side) && grid.unit > 0.0f);
	ca = lb_cluster_surface(a, a->n, &grid, 40, 4.0, NULL, NULL);
	assert_non_null(ca);
	*k0 = ca->k;
	for (size_t f = 0; f < sizeof phis / sizeof phis[0]; f++) {
		lb_guide *b = bent_strip(W, H, phis[f], kind);
		lb_clustering *cb = lb_cluster_surface(b, b->n, &grid, 40, 4.0, NULL, NULL);
		int32_t *from = strip_from(W, H, phis[f]);
		double kept;

		assert_non_null(cb);
		for (uint32_t j = 0; j < b->nfg; j++)
			assert_true(cb->labels[b->fg[j]] >= 0);
		for (int c = 0; c < cb->k; c++)
			for (int d = 0; d < 6; d++)
				assert_true(isfinite(cb->tb[c * 6 + d]));
		kept = kept_share(ca, cb, from);
		worst = kept < worst ? kept : worst;
		free(from);
		lb_clustering_free(cb);
		lb_guide_free(b);
	}
	lb_clustering_free(ca);
	lb_surface_grid_release(&grid);
	lb_guide_free(a);
	return worst;
}

/* guide.position_space rest: a strip that bends between frames (its
 * screen positions and normals change, its rest coordinates do not):
 * the labels of the same rest point agree across frames for >= 95 % of
 * the points. World positions of the bent strip keep fewer (printed, not
 * asserted). */
static void
test_rest_coordinates_stick_to_a_bending_strip(void **state)
{
	(void)state;
	int k_rest, k_world;
	double rest = strip_kept(POS_REST, &k_rest);
	double world = strip_kept(POS_WORLD, &k_world);

	print_message("bent strip, kept their cluster: %.1f %% (rest, k %d), %.1f %% (world, k %d)\n",
		      100 * rest, k_rest, 100 * world, k_world);
	assert_true(k_rest >= 20 && k_rest <= 80);
	assert_true(rest >= 0.95);
}

/* guide.position_space uv: (u, v, 0), a box with a side of 0; the cubes
 * fit it (k near the target, finite axes) and the labels stick. */
static void
test_uv_flat_box(void **state)
{
	(void)state;
	int k;
	double kept = strip_kept(POS_UV, &k);

	print_message("bent strip, uv positions: k %d, kept %.1f %%\n", k, 100 * kept);
	assert_true(k >= 20 && k <= 80);
	assert_true(kept >= 0.95);
}

static void
test_kmeans_normals(void **state)
{
	(void)state;
	lb_guide *g = tu_bumpy_guide(64, 64);
	int32_t *lab = malloc(sizeof(int32_t) * 64 * 64);
	float cen[3 * 6], cen2[3 * 6];
	int used = lb_kmeans_normals(g, g->n, 6, 7, lab, cen, NULL);

	assert_int_equal(used, 6);
	for (int c = 0; c < 6; c++)
		tu_assert_near(sqrt(cen[c * 3] * cen[c * 3] + cen[c * 3 + 1] * cen[c * 3 + 1] +
				    cen[c * 3 + 2] * cen[c * 3 + 2]), 1.0, 1e-5);
	assert_int_equal(lb_kmeans_normals(g, g->n, 6, 7, lab, cen2, NULL), 6);
	assert_memory_equal(cen, cen2, sizeof cen);
	free(lab);
	lb_guide_free(g);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_centres_are_means),
		cmocka_unit_test(test_exact_is_lloyd_fixed_point),
		cmocka_unit_test(test_fast_quality),
		cmocka_unit_test(test_simd_paths_agree),
		cmocka_unit_test(test_deterministic_and_clamped),
		cmocka_unit_test(test_rotation_equivariance),
		cmocka_unit_test(test_no_position_weight),
		cmocka_unit_test(test_normal_index_is_exact),
		cmocka_unit_test(test_no_foreground),
		cmocka_unit_test(test_coherent_under_small_change),
		cmocka_unit_test(test_surface_clusters_stick),
		cmocka_unit_test(test_surface_clusters_follow_a_move),
		cmocka_unit_test(test_surface_simd_paths_agree),
		cmocka_unit_test(test_rest_coordinates_stick_to_a_bending_strip),
		cmocka_unit_test(test_uv_flat_box),
		cmocka_unit_test(test_kmeans_normals),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
