/* Benchmark of the renderer (not a pass/fail test): per-frame medians of
 * every stage and whole-job times, at one thread and at all cores, for
 *  (a) a 32-frame rotation job from one 1024^2 normal map (multilayer),
 *  (b) a 60-frame 1024^2 normal-map sequence (multilayer),
 *  (c) litsphere and (d) styleblit on 1024^2 frames,
 *  (e) decoding one 1024^2 normal map into its guide: the 16-bit RGBA PNG
 *      against the same normals as a half-float RGBA ZIP OpenEXR file and
 *      as a Blender multilayer one,
 *  (f) encoding the final frames of (a) as an animation (src/io/anim.h) in
 *      each format at its defaults: time per frame (wall and CPU: the video
 *      encoders run two threads) and bytes per frame,
 *  (g) the surface clustering of 1024^2 maps with a position pass, and a
 *      sequence job of them.
 * Uses ../shared/data/styleblit-matlab (golem.001-060, styles/01.png) when
 * present (or the folder in $LITBLIT_BENCH_DATA), generated data otherwise.
 * Prints a table and one JSON line per scenario and thread count. PNGs are
 * encoded to memory, not written, so the figures are the renderer's. The
 * setup (decoding the inputs and preparing the plan) is done as the CLI
 * does it, the map's half beside the exemplar's when there are threads;
 * "setup ms" is its wall time and part of the job's. The I/O floor of a
 * job is what its PNG I/O costs alone, at the same thread count: its
 * decodes (the exemplar and every map, as the job decodes them) and the
 * level-1 encodes of its final frames, one after the other. */
#include <errno.h>
#include <stddef.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "core/guide.h"
#include "core/plan.h"
#include "core/sample.h"
#include "io/file.h"
#include "core/heap.h"
#include "core/kmeans.h"
#include "core/kmeans_test.h"
#include "io/anim.h"
#include "io/exr.h"
#include "io/png.h"
#include "core/clock.h"

#include "../exr_write.h"
#include "stats.h"

#define MATLAB_SECONDS_PER_FRAME 5.3	/* the author's code, golem 1024^2 */

/* Inputs of a scenario: encoded PNGs in memory, so decode is measured as
 * part of the job the way the CLI and the daemon do it. */
typedef struct input {
	unsigned char *buf;
	size_t len;
} input;

typedef struct scenario {
	const char *name;
	lb_mode mode;
	int frames;
	int sequence;		/* one map per frame */
	input exemplar;
	input *maps;		/* frames (sequence) or 1 */
} scenario;

typedef struct run {
	const scenario *sc;
	lb_spec spec;
	lb_plan *plan;
	int next;
	pthread_mutex_t lock;
	double *t_decode, *t_cluster, *t_transfer, *t_encode;
	lb_raster **keep;	/* final layers, for the encode-only pass */
	int keeping;		/* the pass that fills keep */
	int failed;
	char msg[LB_ERROR_MSG_MAX + 32];
} run;

static void
die(const char *what, const lb_error *err)
{
	fprintf(stderr, "bench: %s: %s\n", what, err ? err->msg : strerror(errno));
	exit(1);
}

static int
take(run *r)
{
	int f;

	pthread_mutex_lock(&r->lock);
	f = r->failed ? -1 : r->next < r->sc->frames ? r->next++ : -1;
	pthread_mutex_unlock(&r->lock);
	return f;
}

static void *
worker(void *arg)
{
	run *r = arg;
	int f;

	while ((f = take(r)) >= 0) {
		lb_error err;
		lb_frame fr;
		lb_guide *map = NULL;
		double t0 = lb_clock_mono();
		unsigned char *png;
		size_t len;

		if (r->sc->sequence) {
			map = lb_png_decode_guide(r->sc->maps[f].buf, r->sc->maps[f].len,
						  0, NULL, NULL, &err);
			if (map == NULL)
				goto fail;
		}
		r->t_decode[f] = lb_clock_mono() - t0;
		if (lb_plan_render(r->plan, f, map, &fr, &err) < 0) {
			lb_guide_free(map);
			goto fail;
		}
		lb_guide_free(map);
		r->t_cluster[f] = fr.times.cluster;
		r->t_transfer[f] = fr.times.guidance + fr.times.transfer + fr.times.layers;
		t0 = lb_clock_mono();
		if (lb_png_encode(fr.layer[LB_LAYER_FINAL], r->spec.compression, &png,
				  &len, &err) < 0) {
			lb_frame_release(&fr);
			goto fail;
		}
		r->t_encode[f] = lb_clock_mono() - t0;
		free(png);
		if (r->keeping) {
			/* untimed second pass: keep the final layers */
			r->keep[f] = fr.layer[LB_LAYER_FINAL];
			fr.layer[LB_LAYER_FINAL] = NULL;
		}
		lb_frame_release(&fr);
		continue;
fail:
		pthread_mutex_lock(&r->lock);
		r->failed = 1;
		snprintf(r->msg, sizeof r->msg, "frame %d: %s", f, err.msg);
		pthread_mutex_unlock(&r->lock);
	}
	return NULL;
}

typedef struct enc_job {
	lb_raster **r;
	int n, next, level;
	pthread_mutex_t lock;
} enc_job;

static void *
enc_worker(void *arg)
{
	enc_job *j = arg;

	for (;;) {
		int f;
		unsigned char *png;
		size_t len;

		pthread_mutex_lock(&j->lock);
		f = j->next < j->n ? j->next++ : -1;
		pthread_mutex_unlock(&j->lock);
		if (f < 0)
			return NULL;
		if (lb_png_encode(j->r[f], j->level, &png, &len, NULL) == 0)
			free(png);
	}
}

/* The decodes alone: what the job decodes (the exemplar, then every map
 * of a sequence or the one map), in turns over the threads, kept nowhere. */
typedef struct dec_job {
	const scenario *sc;
	int n, next;
	pthread_mutex_t lock;
} dec_job;

static void *
dec_worker(void *arg)
{
	dec_job *j = arg;

	for (;;) {
		int i;
		lb_error err;

		pthread_mutex_lock(&j->lock);
		i = j->next < j->n ? j->next++ : -1;
		pthread_mutex_unlock(&j->lock);
		if (i < 0)
			return NULL;
		if (i == 0)
			lb_image_free(lb_png_decode(j->sc->exemplar.buf, j->sc->exemplar.len,
						    0, NULL, &err));
		else
			lb_guide_free(lb_png_decode_guide(j->sc->maps[i - 1].buf,
							  j->sc->maps[i - 1].len, 0,
							  NULL, NULL, &err));
	}
}

static void
spawn(void *(*fn)(void *), void *arg, int threads)
{
	pthread_t t[64];

	if (threads > 64)
		threads = 64;
	for (int i = 0; i < threads; i++)
		if (pthread_create(&t[i], NULL, fn, arg) != 0)
			die("pthread_create", NULL);
	for (int i = 0; i < threads; i++)
		pthread_join(t[i], NULL);
}

/* The map's half of a one-map job's setup: decode, then lb_plan_add_map. */
typedef struct setup_half {
	const scenario *sc;
	lb_plan *plan;
	lb_guide *map;
	double t_dec, t_prep;
	int rc;
	lb_error err;
} setup_half;

static void *
map_half(void *arg)
{
	setup_half *h = arg;
	double t0 = lb_clock_mono();

	h->map = lb_png_decode_guide(h->sc->maps[0].buf, h->sc->maps[0].len, 0,
				     NULL, NULL, &h->err);
	h->t_dec = lb_clock_mono() - t0;
	if (h->map == NULL)
		return NULL;
	t0 = lb_clock_mono();
	h->rc = lb_plan_add_map(h->plan, h->map, &h->err);
	h->t_prep = lb_clock_mono() - t0;
	return NULL;
}

/* What one run of a scenario measured (seconds; per frame for the stage
 * medians). */
typedef struct figures {
	double dec, cl, tr, en;		/* per-frame stage medians */
	double prep, setup, job, enc_only, ratio, per_frame;
	double floor, fratio;	/* the I/O floor: decodes + encodes alone */
	int w, h, k;
} figures;

static void
bench(const scenario *sc, int threads, figures *out)
{
	run r;
	lb_error err;
	lb_image *ex;
	lb_guide *map = NULL;
	double t0, t1, t_prepare, t_job, t_dec0 = 0, t_enc_only, t_setup;
	double t_dec_only;
	int F = sc->frames;
	enc_job ej;
	dec_job dj;
	setup_half mh;
	pthread_t mt;

	memset(&r, 0, sizeof r);
	r.sc = sc;
	pthread_mutex_init(&r.lock, NULL);
	lb_spec_init(&r.spec);
	r.spec.mode = sc->mode;
	r.spec.frames = F;
	r.spec.n_normals = sc->sequence ? F : 1;
	r.t_decode = calloc((size_t)F, sizeof(double));
	r.t_cluster = calloc((size_t)F, sizeof(double));
	r.t_transfer = calloc((size_t)F, sizeof(double));
	r.t_encode = calloc((size_t)F, sizeof(double));
	r.keep = calloc((size_t)F, sizeof(lb_raster *));

	/* setup as the CLI does it: the map's half (decode, clustering) on a
	 * second thread beside the exemplar's when there is more than one */
	t0 = lb_clock_mono();
	r.plan = lb_plan_alloc(&r.spec, &err);
	if (r.plan == NULL)
		die("plan", &err);
	mh.sc = sc;
	mh.plan = r.plan;
	if (!sc->sequence && threads > 1 &&
	    pthread_create(&mt, NULL, map_half, &mh) != 0)
		die("pthread_create", NULL);
	t1 = lb_clock_mono();
	ex = lb_png_decode(sc->exemplar.buf, sc->exemplar.len, 0, NULL, &err);
	if (ex == NULL)
		die("exemplar", &err);
	t_dec0 = lb_clock_mono() - t1;
	t1 = lb_clock_mono();
	if (lb_plan_add_exemplar(r.plan, ex, &err) < 0)
		die("plan", &err);
	t_prepare = lb_clock_mono() - t1;
	if (!sc->sequence) {
		if (threads > 1)
			pthread_join(mt, NULL);
		else
			map_half(&mh);
		if (mh.map == NULL || mh.rc < 0)
			die(mh.map == NULL ? "normal map" : "plan", &mh.err);
		map = mh.map;
		t_dec0 += mh.t_dec;
		t_prepare += mh.t_prep;
	}
	t_setup = lb_clock_mono() - t0;
	spawn(worker, &r, threads);
	t_job = lb_clock_mono() - t0;
	if (r.failed) {
		fprintf(stderr, "bench: %s\n", r.msg);
		exit(1);
	}
	/* the same frames' PNG encoding alone, at the same thread count, on
	 * layers kept by an untimed second render (the timed one keeps
	 * nothing, as the CLI and the daemon keep nothing) */
	{
		double *save[4] = { r.t_decode, r.t_cluster, r.t_transfer, r.t_encode };
		double *scratch = calloc((size_t)F * 4, sizeof(double));

		r.t_decode = scratch;
		r.t_cluster = scratch + F;
		r.t_transfer = scratch + 2 * F;
		r.t_encode = scratch + 3 * F;
		r.keeping = 1;
		r.next = 0;
		spawn(worker, &r, threads);
		r.t_decode = save[0];
		r.t_cluster = save[1];
		r.t_transfer = save[2];
		r.t_encode = save[3];
		free(scratch);
		if (r.failed) {
			fprintf(stderr, "bench: %s\n", r.msg);
			exit(1);
		}
	}
	memset(&ej, 0, sizeof ej);
	ej.r = r.keep;
	ej.n = F;
	ej.level = r.spec.compression;
	pthread_mutex_init(&ej.lock, NULL);
	t0 = lb_clock_mono();
	spawn(enc_worker, &ej, threads);
	t_enc_only = lb_clock_mono() - t0;
	memset(&dj, 0, sizeof dj);
	dj.sc = sc;
	dj.n = 1 + (sc->sequence ? F : 1);
	pthread_mutex_init(&dj.lock, NULL);
	t0 = lb_clock_mono();
	spawn(dec_worker, &dj, threads);
	t_dec_only = lb_clock_mono() - t0;

	out->dec = bench_median(r.t_decode, F, NULL, NULL) + (sc->sequence ? 0 : t_dec0 / F);
	out->cl = bench_median(r.t_cluster, F, NULL, NULL);
	out->tr = bench_median(r.t_transfer, F, NULL, NULL);
	out->en = bench_median(r.t_encode, F, NULL, NULL);
	out->prep = t_prepare;
	out->setup = t_setup;
	out->job = t_job;
	out->enc_only = t_enc_only;
	out->ratio = t_job / t_enc_only;
	out->per_frame = t_job / F;
	out->floor = t_dec_only + t_enc_only;
	out->fratio = t_job / out->floor;
	out->w = r.keep[0]->w;
	out->h = r.keep[0]->h;
	out->k = r.spec.k;
	for (int f = 0; f < F; f++)
		lb_raster_free(r.keep[f]);
	free(r.keep);
	free(r.t_decode);
	free(r.t_cluster);
	free(r.t_transfer);
	free(r.t_encode);
	lb_plan_free(r.plan);
	lb_guide_free(map);
	lb_image_free(ex);
}

static int
load(const char *path, input *in)
{
	lb_error err;

	if (lb_file_read(path, (size_t)1 << 30, &in->buf, &in->len, &err) < 0)
		return -1;
	return 0;
}

/* Encode a float image as a PNG in memory (16-bit for normal maps). */
static void
encode_float(const lb_image *img, int depth, input *in)
{
	lb_error err;
	lb_raster *r = lb_raster_from_image(img, depth, &err);

	if (r == NULL)
		die("raster", &err);
	if (lb_png_encode(r, 6, &in->buf, &in->len, &err) < 0)
		die("encode", &err);
	lb_raster_free(r);
}

/* The median of field `off` of n runs. */
static double
median_of(const figures *runs, int n, size_t off)
{
	double v[64];

	for (int i = 0; i < n; i++)
		v[i] = *(const double *)(const void *)((const char *)&runs[i] + off);
	return bench_median(v, n, NULL, NULL);
}

/* One table row (unless json) and one JSON line (into jl) for n runs of
 * a scenario: the median of every figure, and the ratio's range. */
static void
report(const scenario *sc, int threads, const figures *runs, int n, int json,
       char *jl, size_t jcap)
{
#define MED(f) median_of(runs, n, offsetof(figures, f))
	double dec = MED(dec), cl = MED(cl), tr = MED(tr), en = MED(en);
	double prep = MED(prep), setup = MED(setup), job = MED(job);
	double enc_only = MED(enc_only), ratio = MED(ratio), pf = MED(per_frame);
	double fl = MED(floor), fratio = MED(fratio);
#undef MED
	double lo = runs[0].ratio, hi = runs[0].ratio;
	double flo = runs[0].fratio, fhi = runs[0].fratio;

	for (int i = 1; i < n; i++) {
		lo = runs[i].ratio < lo ? runs[i].ratio : lo;
		hi = runs[i].ratio > hi ? runs[i].ratio : hi;
		flo = runs[i].fratio < flo ? runs[i].fratio : flo;
		fhi = runs[i].fratio > fhi ? runs[i].fratio : fhi;
	}
	snprintf(jl, jcap, "{\"scenario\":\"%s\",\"mode\":\"%s\",\"frames\":%d,\"threads\":%d,"
		       "\"size\":[%d,%d],\"k\":%d,\"runs\":%d,"
		       "\"median_ms\":{\"decode\":%.3f,\"cluster\":%.3f,\"transfer\":%.3f,"
		       "\"encode\":%.3f},\"prepare_ms\":%.3f,\"setup_ms\":%.3f,\"job_s\":%.4f,"
		       "\"encode_only_s\":%.4f,\"job_over_encode\":%.3f,"
		       "\"job_over_encode_range\":[%.3f,%.3f],\"io_floor_s\":%.4f,"
		       "\"job_over_floor\":%.3f,\"job_over_floor_range\":[%.3f,%.3f],"
		       "\"wall_ms_per_frame\":%.3f,\"speedup_vs_matlab\":%.0f}",
		       sc->name, lb_mode_name(sc->mode), sc->frames, threads,
		       runs[0].w, runs[0].h, runs[0].k, n, dec * 1e3, cl * 1e3, tr * 1e3,
		       en * 1e3, prep * 1e3, setup * 1e3, job, enc_only, ratio, lo, hi,
		       fl, fratio, flo, fhi, pf * 1e3, MATLAB_SECONDS_PER_FRAME / pf);
	if (!json)
		printf("%-10s %-10s %3d %2d | %7.2f %7.2f %8.2f %7.2f | %8.1f %8.3f %8.3f %6.2f %6.2f | %7.2f %6.0fx\n",
		       sc->name, lb_mode_name(sc->mode), sc->frames, threads, dec * 1e3,
		       cl * 1e3, tr * 1e3, en * 1e3, setup * 1e3, job, enc_only, ratio,
		       fratio, pf * 1e3, MATLAB_SECONDS_PER_FRAME / pf);
	fflush(stdout);
}

/* (e): the map's normals as OpenEXR files in two layouts, and the medians
 * of `runs` decodes of each into its guide, interleaved with the 16-bit
 * PNG's (the same normals):
 *   rgba     a plain half RGBA ZIP file (signed normals in R, G, B and the
 *            alpha; the channels sorted A, B, G, R, as every writer does);
 *   blender  one part as Blender 3.4 writes a multilayer render at colour
 *            depth 16 (half) and ZIP: the channels sorted by name,
 *            ViewLayer.Combined.{A,B,G,R} in half, ViewLayer.Depth.Z and
 *            ViewLayer.Normal.{X,Y,Z} in float (Blender keeps data passes
 *            float whatever the depth), 16 scanlines a chunk; the reader
 *            takes ViewLayer.Normal and the alpha ViewLayer.Combined.A.
 * Each EXR is decoded on one thread and on two (lb_exr_decode_guide_threads:
 * the chunks shared out; the same guide). The breakdown, one thread's
 * medians: "OpenEXRCore's own read and zlib inflate" is that library
 * reading and decompressing every chunk with nothing unpacked (the first
 * step of the decode before it inflated ZIP chunks itself, with libdeflate
 * now: a comparison, not a part of ours), "convert" the guide's
 * conversion of the decoded rows (lb_guide_put_row and lb_guide_index,
 * which the PNG's decode does too; for the PNG, "libpng's decode" is
 * lb_png_decode alone). */
enum { E_RGBA, E_BLENDER, E_LAYOUTS };
static const char *const e_name[E_LAYOUTS] = { "rgba", "blender" };
static const char *const e_desc[E_LAYOUTS] = {
	"half RGBA ZIP", "Blender multilayer (Combined half, Depth + Normal float) ZIP"
};

/* Write layout `lay` of the normals and alpha in planes pl (n.x, n.y,
 * n.z signed, alpha) to a temporary file and read it back into *out. */
static void
e_write(int lay, int w, int h, float *const *pl, input *out)
{
	char path[] = "/tmp/lbbench.XXXXXX";
	size_t npx = (size_t)w * h;
	float *shade = malloc(npx * sizeof(float)), *depth = malloc(npx * sizeof(float));
	lb_error err;
	int fd, nch = 0;
	tx_chan ch[8];

	if (shade == NULL || depth == NULL)
		die("decode bench", NULL);
	/* the beauty pass: a grey Lambert shading (premultiplied, as Blender's
	 * Combined is), the depth: a camera 10 units away, 1e10 on the
	 * background (Blender's) */
	for (size_t i = 0; i < npx; i++) {
		double l = 0.3 * pl[0][i] + 0.5 * pl[1][i] + 0.81 * pl[2][i];

		shade[i] = (float)(pl[3][i] * (0.1 + 0.9 * (l > 0 ? l : 0)));
		depth[i] = pl[3][i] > 0 ? 10.0f - pl[2][i] : 1e10f;
	}
	if (lay == E_RGBA) {
		ch[nch++] = (tx_chan){ "A", 1, pl[3] };
		ch[nch++] = (tx_chan){ "B", 1, pl[2] };
		ch[nch++] = (tx_chan){ "G", 1, pl[1] };
		ch[nch++] = (tx_chan){ "R", 1, pl[0] };
	} else {
		ch[nch++] = (tx_chan){ "ViewLayer.Combined.A", 1, pl[3] };
		ch[nch++] = (tx_chan){ "ViewLayer.Combined.B", 1, shade };
		ch[nch++] = (tx_chan){ "ViewLayer.Combined.G", 1, shade };
		ch[nch++] = (tx_chan){ "ViewLayer.Combined.R", 1, shade };
		ch[nch++] = (tx_chan){ "ViewLayer.Depth.Z", 0, depth };
		ch[nch++] = (tx_chan){ "ViewLayer.Normal.X", 0, pl[0] };
		ch[nch++] = (tx_chan){ "ViewLayer.Normal.Y", 0, pl[1] };
		ch[nch++] = (tx_chan){ "ViewLayer.Normal.Z", 0, pl[2] };
	}
	fd = mkstemp(path);
	if (fd < 0)
		die("decode bench: temp file", NULL);
	close(fd);
	{
		tx_part p = { NULL, ch, nch, { 0, 0, 0, 0 }, EXR_COMPRESSION_ZIP, 0, 0,
			      0, 0 };

		if (tx_write(path, w, h, &p, 1) != 0 ||
		    lb_file_read(path, (size_t)1 << 30, &out->buf, &out->len, &err) < 0)
			die("decode bench: writing the EXR", &err);
	}
	unlink(path);
	free(shade);
	free(depth);
}

static exr_result_t
e_unpack_nothing(exr_decode_pipeline_t *dec)
{
	(void)dec;
	return EXR_ERR_SUCCESS;
}

static int64_t
e_read(exr_const_context_t ctxt, void *ud, void *buf, uint64_t sz,
       uint64_t off, exr_stream_error_func_ptr_t error_cb)
{
	const input *in = ud;

	(void)ctxt;
	(void)error_cb;
	if (off >= in->len)
		return 0;
	if (sz > in->len - off)
		sz = in->len - off;
	memcpy(buf, in->buf + off, sz);
	return (int64_t)sz;
}

static int64_t
e_size(exr_const_context_t ctxt, void *ud)
{
	(void)ctxt;
	return (int64_t)((const input *)ud)->len;
}

/* Read and decompress every chunk of the (scanline) file, unpacking
 * nothing: the library's part of a decode. */
static void
e_inflate(const input *in)
{
	exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
	exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
	exr_context_t ctx = NULL;
	exr_attr_box2i_t dw;
	int32_t lines = 1;
	int first = 1;

	init.user_data = (void *)in;
	init.read_fn = e_read;
	init.size_fn = e_size;
	if (exr_start_read(&ctx, "<memory>", &init) != EXR_ERR_SUCCESS)
		die("decode bench: the EXR's header", NULL);
	exr_get_data_window(ctx, 0, &dw);
	exr_get_scanlines_per_chunk(ctx, 0, &lines);
	for (int y = dw.min.y; y <= dw.max.y; y += lines) {
		exr_chunk_info_t ci;

		if (exr_read_scanline_chunk_info(ctx, 0, y, &ci) != EXR_ERR_SUCCESS ||
		    (first ? exr_decoding_initialize(ctx, 0, &ci, &dec)
			   : exr_decoding_update(ctx, 0, &ci, &dec)) != EXR_ERR_SUCCESS)
			die("decode bench: a chunk", NULL);
		if (first) {
			/* one channel "filled", so that the library picks its
			 * routines; its unpacking replaced by nothing */
			dec.channels[0].decode_to_ptr = (uint8_t *)&lines;
			dec.channels[0].user_pixel_stride = 4;
			dec.channels[0].user_line_stride = 0;
			dec.channels[0].user_bytes_per_element = 4;
			dec.channels[0].user_data_type = EXR_PIXEL_FLOAT;
			if (exr_decoding_choose_default_routines(ctx, 0, &dec) !=
			    EXR_ERR_SUCCESS)
				die("decode bench: the EXR's routines", NULL);
			first = 0;
		}
		dec.unpack_and_convert_fn = e_unpack_nothing;
		if (exr_decoding_run(ctx, 0, &dec) != EXR_ERR_SUCCESS)
			die("decode bench: a chunk", NULL);
	}
	if (!first)
		exr_decoding_destroy(ctx, &dec);
	exr_finish(&ctx);
}

/* The guide's conversion alone: the rows of img (3 or 4 floats a pixel)
 * into a new guide by cv, then its index. */
static void
e_convert(const lb_image *img, const lb_guide_conv *cv)
{
	lb_error err;
	lb_guide *g = lb_guide_new(img->w, img->h, &err);

	if (g == NULL)
		die("decode bench", &err);
	g->has_alpha = img->c == 4;
	for (int y = 0; y < img->h; y++)
		lb_guide_put_row(g, y, img->px + (size_t)y * img->w * img->c, img->c,
				 cv);
	lb_guide_index(g);
	lb_guide_free(g);
}

static void
bench_decode(const input *png, int runs, int json, char jl[][1024], int *nj)
{
	static const lb_guide_conv exr_cv = { .signed_values = 1, .fg_by_length = 1 };
	lb_error err;
	lb_image *img = lb_png_decode(png->buf, png->len, 0, NULL, &err);
	lb_image *rows[E_LAYOUTS];
	input exr[E_LAYOUTS];
	/* [0] the PNG, [1 + layout] the EXRs on one thread, [1 + E_LAYOUTS +
	 * layout] on two: wall, CPU; and the breakdown (one thread's) */
	enum { NT = 1 + 2 * E_LAYOUTS };
	double t[NT][64], c[NT][64];
	double inf[1 + E_LAYOUTS][64], cvt[1 + E_LAYOUTS][64];
	double mt[NT], mc[NT], mi[1 + E_LAYOUTS], mv[1 + E_LAYOUTS];
	float *pl[4];
	size_t npx;

	if (img == NULL || img->c != 4)
		die("decode bench: the map", &err);
	npx = (size_t)img->w * img->h;
	for (int k = 0; k < 4; k++) {
		pl[k] = malloc(npx * sizeof(float));
		if (pl[k] == NULL)
			die("decode bench", NULL);
		for (size_t i = 0; i < npx; i++) {
			float v = img->px[i * 4 + k];

			pl[k][i] = k < 3 ? 2.0f * v - 1.0f : v;
		}
	}
	for (int l = 0; l < E_LAYOUTS; l++) {
		e_write(l, img->w, img->h, pl, &exr[l]);
		rows[l] = lb_exr_decode(exr[l].buf, exr[l].len, 0, NULL, NULL, &err);
		if (rows[l] == NULL)
			die("decode bench: the EXR", &err);
	}
	if (runs > 64)
		runs = 64;
	for (int r = 0; r < runs; r++) {
		for (int l = 0; l < NT; l++) {
			double c0 = bench_process_cpu(), t0 = lb_clock_mono(), c1, t1;
			const input *e = &exr[(l - 1) % E_LAYOUTS];
			lb_guide *g;

			g = l == 0 ? lb_png_decode_guide(png->buf, png->len, 0, NULL,
							 NULL, &err)
				   : lb_exr_decode_guide_threads(e->buf, e->len, 0, NULL,
								 NULL, l > E_LAYOUTS ? 2 : 1,
								 NULL, &err);
			c1 = bench_process_cpu();
			t1 = lb_clock_mono();
			if (g == NULL)
				die("decode bench", &err);
			lb_guide_free(g);
			t[l][r] = t1 - t0;
			c[l][r] = c1 - c0;
		}
		/* the breakdown, one thread's CPU time */
		for (int l = 0; l < 1 + E_LAYOUTS; l++) {
			double c0 = bench_process_cpu(), c1;

			if (l == 0) {
				lb_image *im = lb_png_decode(png->buf, png->len, 0,
							     NULL, &err);

				if (im == NULL)
					die("decode bench", &err);
				lb_image_free(im);
			} else {
				e_inflate(&exr[l - 1]);
			}
			c1 = bench_process_cpu();
			e_convert(l == 0 ? img : rows[l - 1], l == 0 ? NULL : &exr_cv);
			inf[l][r] = c1 - c0;
			cvt[l][r] = bench_process_cpu() - c1;
		}
	}
	/* each run's EXR / PNG (wall), before the medians sort the times */
	double q[NT][64], lo[NT], hi[NT], mq[NT];

	for (int l = 1; l < NT; l++) {
		lo[l] = 1e9;
		hi[l] = 0;
		for (int r = 0; r < runs; r++) {
			q[l][r] = t[l][r] / t[0][r];
			lo[l] = q[l][r] < lo[l] ? q[l][r] : lo[l];
			hi[l] = q[l][r] > hi[l] ? q[l][r] : hi[l];
		}
		mq[l] = bench_median(q[l], runs, NULL, NULL);
	}
	for (int l = 0; l < NT; l++) {
		mt[l] = bench_median(t[l], runs, NULL, NULL);
		mc[l] = bench_median(c[l], runs, NULL, NULL);
	}
	for (int l = 0; l < 1 + E_LAYOUTS; l++) {
		mi[l] = bench_median(inf[l], runs, NULL, NULL);
		mv[l] = bench_median(cvt[l], runs, NULL, NULL);
	}
	if (!json) {
		printf("e-decode   %dx%d map into its guide (%d runs interleaved, medians of wall / CPU time):\n",
		       img->w, img->h, runs);
		printf("           16-bit PNG %zu bytes: %.1f / %.1f ms (libpng's decode %.1f, convert %.1f)\n",
		       png->len, mt[0] * 1e3, mc[0] * 1e3, mi[0] * 1e3, mv[0] * 1e3);
	}
	for (int l = 0; l < E_LAYOUTS; l++) {
		int l2 = 1 + E_LAYOUTS + l;

		if (!json)
			printf("           %-7s %s %zu bytes: %.1f / %.1f ms (OpenEXRCore's own read and zlib inflate, for comparison, %.1f; convert %.1f), "
			       "EXR / PNG %.2f (runs %.2f..%.2f); 2 threads %.1f / %.1f ms, %.2f (%.2f..%.2f)\n",
			       e_name[l], e_desc[l], exr[l].len, mt[l + 1] * 1e3,
			       mc[l + 1] * 1e3, mi[l + 1] * 1e3, mv[l + 1] * 1e3,
			       mq[l + 1], lo[l + 1], hi[l + 1], mt[l2] * 1e3, mc[l2] * 1e3,
			       mq[l2], lo[l2], hi[l2]);
		snprintf(jl[(*nj)++], 1024,
			 "{\"scenario\":\"e-decode\",\"layout\":\"%s\",\"w\":%d,\"h\":%d,\"runs\":%d,"
			 "\"png_bytes\":%zu,\"png_ms\":%.2f,\"png_cpu_ms\":%.2f,\"exr_bytes\":%zu,"
			 "\"exr_ms\":%.2f,\"exr_cpu_ms\":%.2f,\"lib_inflate_ms\":%.2f,"
			 "\"exr_convert_ms\":%.2f,\"exr_over_png\":%.3f,"
			 "\"exr_over_png_min\":%.3f,\"exr_over_png_max\":%.3f,"
			 "\"exr2_ms\":%.2f,\"exr2_cpu_ms\":%.2f,\"exr2_over_png\":%.3f,"
			 "\"exr2_over_png_min\":%.3f,\"exr2_over_png_max\":%.3f}",
			 e_name[l], img->w, img->h, runs, png->len, mt[0] * 1e3, mc[0] * 1e3,
			 exr[l].len, mt[l + 1] * 1e3, mc[l + 1] * 1e3, mi[l + 1] * 1e3,
			 mv[l + 1] * 1e3, mq[l + 1], lo[l + 1], hi[l + 1], mt[l2] * 1e3,
			 mc[l2] * 1e3, mq[l2], lo[l2], hi[l2]);
	}
	for (int k = 0; k < 4; k++)
		free(pl[k]);
	for (int l = 0; l < E_LAYOUTS; l++) {
		free(exr[l].buf);
		lb_image_free(rows[l]);
	}
	lb_image_free(img);
}

/* (f): render `frames` frames of the rotation job (untimed), then write
 * them as each animation format to a temporary file, timing open + every
 * add + close. */
static void
bench_anim(const scenario *sc, int frames, int json, char jl[][1024], int *nj)
{
	lb_spec spec;
	lb_plan *plan;
	lb_error err;
	lb_image *ex;
	lb_guide *map;
	lb_raster **fr = calloc((size_t)frames, sizeof *fr);

	lb_spec_init(&spec);
	spec.mode = sc->mode;
	spec.frames = frames;
	spec.n_normals = 1;
	plan = lb_plan_alloc(&spec, &err);
	ex = lb_png_decode(sc->exemplar.buf, sc->exemplar.len, 0, NULL, &err);
	map = lb_png_decode_guide(sc->maps[0].buf, sc->maps[0].len, 0, NULL,
				  NULL, &err);
	if (fr == NULL || plan == NULL || ex == NULL || map == NULL ||
	    lb_plan_add_exemplar(plan, ex, &err) < 0 ||
	    lb_plan_add_map(plan, map, &err) < 0)
		die("anim bench: setup", &err);
	for (int f = 0; f < frames; f++) {
		lb_frame out;

		memset(&out, 0, sizeof out);
		if (lb_plan_render(plan, f, NULL, &out, &err) < 0)
			die("anim bench: render", &err);
		fr[f] = out.layer[LB_LAYER_FINAL];
		out.layer[LB_LAYER_FINAL] = NULL;
		lb_frame_release(&out);
	}
	if (!json)
		printf("f-anim     %d frames of a-rotation (%dx%d) as an animation at the defaults:\n",
		       frames, fr[0]->w, fr[0]->h);
	for (int fmt = 0; fmt < LB_ANIM_NFORMATS; fmt++) {
		char path[64];
		lb_anim_opts o;
		lb_anim *a;
		double t0, c0, wall, cpu;
		unsigned char *buf = NULL;
		size_t len = 0;
		int fd;

		snprintf(path, sizeof path, "/tmp/lbbench-anim.XXXXXX");
		fd = mkstemp(path);
		if (fd < 0)
			die("anim bench: temp file", NULL);
		close(fd);
		lb_anim_opts_init(&o);
		o.format = (lb_anim_format)fmt;
		o.fps = spec.fps;
		t0 = lb_clock_mono();
		c0 = bench_process_cpu();
		a = lb_anim_open(path, fr[0]->w, fr[0]->h, &o, &err);
		if (a == NULL)
			die(lb_anim_format_name(o.format), &err);
		for (int f = 0; f < frames; f++)
			if (lb_anim_add(a, fr[f], &err) < 0)
				die(lb_anim_format_name(o.format), &err);
		if (lb_anim_close(a, &err) < 0)
			die(lb_anim_format_name(o.format), &err);
		wall = (lb_clock_mono() - t0) / frames;
		cpu = (bench_process_cpu() - c0) / frames;
		if (lb_file_read(path, (size_t)1 << 31, &buf, &len, &err) < 0)
			die("anim bench: reading back", &err);
		free(buf);
		unlink(path);
		if (!json)
			printf("           %-5s %7.1f ms/frame wall %7.1f ms/frame CPU %9zu bytes (%zu per frame)\n",
			       lb_anim_format_name(o.format), wall * 1e3, cpu * 1e3,
			       len, len / (size_t)frames);
		snprintf(jl[(*nj)++], 1024,
			 "{\"scenario\":\"f-anim\",\"format\":\"%s\",\"w\":%d,\"h\":%d,"
			 "\"frames\":%d,\"ms_per_frame\":%.2f,\"cpu_ms_per_frame\":%.2f,"
			 "\"bytes\":%zu}", lb_anim_format_name(o.format), fr[0]->w,
			 fr[0]->h, frames, wall * 1e3, cpu * 1e3, len);
	}
	for (int f = 0; f < frames; f++)
		lb_raster_free(fr[f]);
	free(fr);
	lb_plan_free(plan);
	lb_guide_free(map);
	lb_image_free(ex);
	/* spec owns no strings: n_normals only tells the plan it is one map */
}

/* (g): the surface clustering (lb_cluster_surface) of maps with a position
 * pass, made as tests/exrgen --position makes one (x / w, -y / h and
 * 10 - n.z, the depth exrgen writes), in the grid fitted to the first.
 * Per-frame medians of this thread's CPU time over `runs` passes over the
 * frames, with its steps (the features; the cubes: binning, start, pixels
 * by cube; the assignment to the centres of the 27 cubes around; the
 * result), then one sequence job of those maps at one thread (decode the
 * PNG, set the positions, lb_plan_render, encode): CPU time per frame. */
static void
g_set_position(lb_guide *g)
{
	lb_error err;
	lb_image *pos = lb_image_new(g->w, g->h, 3, &err);

	if (pos == NULL)
		die("surface bench", &err);
	memset(pos->px, 0, sizeof(float) * 3 * (size_t)g->w * g->h);
	for (uint32_t j = 0; j < g->nfg; j++) {
		uint32_t i = g->fg[j];
		float *q = pos->px + (size_t)i * 3;

		q[0] = (float)(i % (uint32_t)g->w) / g->w;
		q[1] = -(float)(i / (uint32_t)g->w) / g->h;
		q[2] = 10.0f - g->n[(size_t)i * 3 + 2];
	}
	if (lb_guide_set_position(g, pos, &err) < 0)
		die("surface bench: the position pass", &err);
	lb_image_free(pos);
}

static void
bench_surface(const input *ex, const input *maps, int frames, int runs,
	      int json, char jl[][1024], int *nj)
{
	enum { G_MAXF = 64, G_MAXR = 16 };
	lb_error err;
	lb_spec spec;
	lb_surface_grid grid;
	lb_guide *g[G_MAXF];
	lb_kmeans_opts opts;
	double tot[G_MAXF * G_MAXR], st[4][G_MAXF * G_MAXR], m[5], lo = 1e9, hi = 0;
	double job[G_MAXF], jcl[G_MAXF], jcpu, mj, mjc;
	int ns = 0, kk = 0;
	lb_plan *plan;
	lb_image *exi;

	frames = frames > G_MAXF ? G_MAXF : frames;
	runs = runs > G_MAXR ? G_MAXR : runs;
	lb_spec_init(&spec);
	for (int f = 0; f < frames; f++) {
		g[f] = lb_png_decode_guide(maps[f].buf, maps[f].len, 0, NULL, NULL, &err);
		if (g[f] == NULL)
			die("surface bench: a map", &err);
		g_set_position(g[f]);
	}
	if (lb_surface_grid_fit(g[0], spec.k, &grid, &err) < 0)
		die("surface bench: the grid", &err);
	memset(&opts, 0, sizeof opts);
	for (int r = 0; r < runs; r++)
		for (int f = 0; f < frames; f++, ns++) {
			double s4[4] = { 0, 0, 0, 0 }, c0;
			lb_clustering *c;

			opts.stage_cpu = s4;
			c0 = bench_thread_cpu();
			c = lb_cluster_surface(g[f], g[f]->n, &grid, spec.k, spec.wp,
					       &opts, &err);
			tot[ns] = bench_thread_cpu() - c0;
			if (c == NULL)
				die("surface bench: clustering", &err);
			kk = c->k;
			lb_clustering_free(c);
			for (int i = 0; i < 4; i++)
				st[i][ns] = s4[i];
			lo = tot[ns] < lo ? tot[ns] : lo;
			hi = tot[ns] > hi ? tot[ns] : hi;
		}
	m[0] = bench_median(tot, ns, NULL, NULL);
	for (int i = 0; i < 4; i++)
		m[i + 1] = bench_median(st[i], ns, NULL, NULL);
	/* the whole job, one thread */
	spec.mode = LB_MODE_MULTILAYER;
	spec.frames = frames;
	spec.n_normals = frames;
	plan = lb_plan_alloc(&spec, &err);
	exi = lb_png_decode(ex->buf, ex->len, 0, NULL, &err);
	if (plan == NULL || exi == NULL || lb_plan_add_exemplar(plan, exi, &err) < 0 ||
	    lb_plan_set_surface(plan, g[0], &err) < 0)
		die("surface bench: the job's setup", &err);
	jcpu = bench_process_cpu();
	for (int f = 0; f < frames; f++) {
		double c0 = bench_process_cpu();
		lb_guide *map = lb_png_decode_guide(maps[f].buf, maps[f].len, 0, NULL,
						    NULL, &err);
		lb_frame fr;
		unsigned char *png;
		size_t len;

		if (map == NULL)
			die("surface bench: a map", &err);
		g_set_position(map);
		if (lb_plan_render(plan, f, map, &fr, &err) < 0 ||
		    lb_png_encode(fr.layer[LB_LAYER_FINAL], spec.compression, &png,
				  &len, &err) < 0)
			die("surface bench: a frame", &err);
		free(png);
		jcl[f] = fr.times.cluster;
		lb_frame_release(&fr);
		lb_guide_free(map);
		job[f] = bench_process_cpu() - c0;
	}
	jcpu = bench_process_cpu() - jcpu;
	mj = bench_median(job, frames, NULL, NULL);
	mjc = bench_median(jcl, frames, NULL, NULL);
	if (!json) {
		printf("g-surface  %dx%d maps with a position pass (exrgen's), k %d (%d clusters), %d frames x %d runs, CPU ms:\n",
		       g[0]->w, g[0]->h, spec.k, kk, frames, runs);
		printf("           clustering %.1f per frame (%.1f..%.1f): features %.1f, cubes %.1f, assignment %.1f, result %.1f\n",
		       m[0] * 1e3, lo * 1e3, hi * 1e3, m[1] * 1e3, m[2] * 1e3, m[3] * 1e3,
		       m[4] * 1e3);
		printf("           job (decode, positions, render, encode; 1 thread) %.1f per frame, %.2f s; its cluster stage %.1f (wall)\n",
		       mj * 1e3, jcpu, mjc * 1e3);
	}
	snprintf(jl[(*nj)++], 1024,
		 "{\"scenario\":\"g-surface\",\"w\":%d,\"h\":%d,\"k\":%d,\"clusters\":%d,"
		 "\"frames\":%d,\"runs\":%d,\"cluster_cpu_ms\":%.2f,\"cluster_cpu_min_ms\":%.2f,"
		 "\"cluster_cpu_max_ms\":%.2f,\"features_ms\":%.2f,\"cubes_ms\":%.2f,"
		 "\"assign_ms\":%.2f,\"result_ms\":%.2f}",
		 g[0]->w, g[0]->h, spec.k, kk, frames, runs, m[0] * 1e3, lo * 1e3,
		 hi * 1e3, m[1] * 1e3, m[2] * 1e3, m[3] * 1e3, m[4] * 1e3);
	snprintf(jl[(*nj)++], 1024,
		 "{\"scenario\":\"g-surface-job\",\"mode\":\"multilayer\",\"w\":%d,\"h\":%d,"
		 "\"frames\":%d,\"threads\":1,\"cpu_ms_per_frame\":%.2f,\"job_cpu_s\":%.3f,"
		 "\"cluster_ms\":%.2f}",
		 g[0]->w, g[0]->h, frames, mj * 1e3, jcpu, mjc * 1e3);
	lb_plan_free(plan);
	lb_image_free(exi);
	lb_surface_grid_release(&grid);
	for (int f = 0; f < frames; f++)
		lb_guide_free(g[f]);
}

int
main(int argc, char **argv)
{
	const char *dir = getenv("LITBLIT_BENCH_DATA");
	char path[4096];
	int json = 0, quick = 0, all = (int)sysconf(_SC_NPROCESSORS_ONLN);
	input ex, *maps;
	int real = 1, nseq = 60, one_thread = 0, repeat = 1;
	const char *only = NULL;

	for (int i = 1; i < argc; i++) {
		if (strcmp(argv[i], "--json") == 0)
			json = 1;
		else if (strcmp(argv[i], "--quick") == 0)
			quick = 1;
		else if (strncmp(argv[i], "--data=", 7) == 0)
			dir = argv[i] + 7;
		else if (strncmp(argv[i], "--only=", 7) == 0)
			only = argv[i] + 7;
		else if (strcmp(argv[i], "--one-thread") == 0)
			one_thread = 1;
		else if (strncmp(argv[i], "--repeat=", 9) == 0 &&
			 (repeat = atoi(argv[i] + 9)) >= 1 && repeat <= 64)
			;
		else {
			fprintf(stderr, "usage: bench [--json] [--quick] [--only=a|b|c|d|e|f|g] [--one-thread] [--repeat=N] [--data=DIR]\n"
				"  --json        only the JSON lines\n"
				"  --quick       fewer frames\n"
				"  --only=X      only the scenarios whose name starts with X\n"
				"  --one-thread  skip the all-cores runs\n"
				"  --repeat=N    run each N times (1..64), report medians and the ratio's range\n");
			return 2;
		}
	}
	if (dir == NULL)
		dir = "../shared/data/styleblit-matlab";
	lb_heap_tune();	/* as the CLI does */
	lb_heap_hugepages((size_t)192 << 20);
	if (all < 1)
		all = 1;
	if (quick)
		nseq = 8;
	maps = calloc((size_t)nseq, sizeof(input));
	snprintf(path, sizeof path, "%s/styles/01.png", dir);
	if (load(path, &ex) < 0)
		real = 0;
	for (int f = 0; real && f < nseq; f++) {
		snprintf(path, sizeof path, "%s/golem/golem.%03d.png", dir, f + 1);
		if (load(path, &maps[f]) < 0)
			real = 0;
	}
	if (!real) {
		lb_error err;
		lb_image *img = lb_sample_exemplar(486, 1, &err);

		fprintf(stderr, "bench: %s not found, using generated data\n", dir);
		if (img == NULL)
			die("sample", &err);
		encode_float(img, 8, &ex);
		lb_image_free(img);
		for (int f = 0; f < nseq; f++) {
			img = lb_sample_normals(1024, 1024, -30.0 + 60.0 * f / (nseq - 1), &err);
			if (img == NULL)
				die("sample", &err);
			encode_float(img, 16, &maps[f]);
			lb_image_free(img);
		}
	}
	scenario sc[] = {
		{ "a-rotation", LB_MODE_MULTILAYER, quick ? 8 : 32, 0, ex, maps },
		{ "b-sequence", LB_MODE_MULTILAYER, nseq, 1, ex, maps },
		{ "c-litsphere", LB_MODE_LITSPHERE, quick ? 8 : 32, 0, ex, maps },
		{ "d-styleblit", LB_MODE_STYLEBLIT, quick ? 4 : 16, 0, ex, maps },
	};
	if (!json) {
		printf("data: %s\n", real ? dir : "generated (litblit sample)");
		printf("%-10s %-10s %3s %2s | %7s %7s %8s %7s | %8s %8s %8s %6s %6s | %7s %7s\n",
		       "scenario", "mode", "F", "th", "decode", "cluster", "transfer",
		       "encode", "setup ms", "job s", "enc s", "ratio", "floor", "ms/fr", "matlab");
		printf("%-27s   (per-frame medians, ms)         | (whole job; ratio = job / encode alone,\n", "");
		printf("%-27s                                   |  floor = job / (its decodes + encodes alone))\n", "");
	}
	/* the table as it goes, then one JSON line per row */
	char jl[24][1024];
	int nj = 0;
	figures runs[64];

	for (size_t s = 0; s < sizeof sc / sizeof sc[0]; s++) {
		if (only != NULL && strncmp(sc[s].name, only, strlen(only)) != 0)
			continue;
		for (int pass = 0; pass < (all > 1 && !one_thread ? 2 : 1); pass++) {
			int th = pass == 0 ? 1 : all;

			for (int r = 0; r < repeat; r++)
				bench(&sc[s], th, &runs[r]);
			report(&sc[s], th, runs, repeat, json, jl[nj++], sizeof jl[0]);
		}
	}
	if (only == NULL || strncmp("e-decode", only, strlen(only)) == 0)
		bench_decode(&maps[0], quick ? 5 : 21, json, jl, &nj);
	if (only == NULL || strncmp("f-anim", only, strlen(only)) == 0)
		bench_anim(&sc[0], quick ? 8 : 24, json, jl, &nj);
	if (only == NULL || strncmp("g-surface", only, strlen(only)) == 0)
		bench_surface(&ex, maps, quick ? 4 : 8, quick ? 3 : 5, json, jl, &nj);
	for (int i = 0; i < nj; i++)
		printf("%s\n", jl[i]);
	return 0;
}
