/* The clustering's test-only knobs: the reference schedule, an iteration
 * cap and the SSE2 search on an AVX2 CPU, for the tests that compare the
 * fast paths against them. Included by the tests and the k-means sources
 * only; programs pass NULL options. */
#ifndef LB_KMEANS_TEST_H
#define LB_KMEANS_TEST_H

/* Tuning of lb_cluster and lb_cluster_surface (kmeans.h, which names the
 * type lb_kmeans_opts; include it first); zeroes mean the defaults (those
 * of opts == NULL). */
struct lb_kmeans_opts {
	int max_iter;	/* Lloyd iterations at most (default 40; with
			 * exact, 1000 for lb_cluster, 200 for
			 * lb_cluster_surface) */
	int exact;	/* 1: every iteration on all pixels until no label
			 * changes (the reference); 0: the fast schedule:
			 * Lloyd on 1/16 then 1/4 of the pixels, then at
			 * most 4 passes on all (within 3% of the
			 * reference's inertia on real normal maps) */
	int sse2_only;	/* 1: search with SSE2 even on a CPU with AVX2
			 * (which gives the same bits; for the tests) */
	int index;	/* at wp = 0, the grid over normal space: 0 from
			 * 256 clusters (below, testing every centre is
			 * faster), 1 at any k, -1 never (every search
			 * tests every centre); the same labels either
			 * way (for the tests) */
	int scalar;	/* lb_cluster_surface: assign with the scalar
			 * kernel, the reference its SIMD paths (SSE2,
			 * or AVX2 unless sse2_only) match bit for bit */
	double *stage_cpu;	/* lb_cluster_surface only, NULL or 4 doubles
				 * it adds to: this thread's CPU seconds in
				 * its steps, [0] the features, [1] the cubes
				 * (binning, start, pixels by cube), [2] the
				 * assignment, [3] the result (the bench) */
};

#endif
