/* Maps in either format (src/io/map.c): told apart by their first bytes,
 * probed, decoded into guides and position images, verified, read from
 * files, and a file's size from its header (lb_map_file_info), with the
 * errors a user sees. The same sphere is written as a 16-bit PNG (libpng,
 * lb_png_encode) and as OpenEXR (OpenEXRCore, tests/exr_write.h; one file
 * by OpenImageIO when python3-openimageio is there). */
#include "testutil.h"

#include <sys/stat.h>

#include "../exr_write.h"
#include "core/guide.h"
#include "io/file.h"
#include "io/map.h"
#include "io/png.h"

#define W 40
#define H 30

typedef struct fixture {
	char dir[64];
	/* the sphere, signed, with its coverage */
	float nx[W * H], ny[W * H], nz[W * H], a[W * H];
	unsigned char *png, *exr;
	size_t png_len, exr_len;
	char png_path[128], exr_path[128];
} fixture;

static void
path_in(const fixture *fx, char *out, size_t n, const char *name)
{
	assert_true(snprintf(out, n, "%s/%s", fx->dir, name) < (int)n);
}

/* The sphere of tu_sphere_normals (radius 0.9), signed. */
static void
make_sphere(fixture *fx, const lb_image *img)
{
	for (int i = 0; i < W * H; i++) {
		const float *p = img->px + (size_t)i * 4;

		fx->a[i] = p[3];
		fx->nx[i] = p[3] > 0 ? p[0] * 2 - 1 : 0;
		fx->ny[i] = p[3] > 0 ? p[1] * 2 - 1 : 0;
		fx->nz[i] = p[3] > 0 ? p[2] * 2 - 1 : 0;
	}
}

/* A Blender-like file: ViewLayer.Combined.A, .Depth.Z, .Normal.XYZ,
 * `comments` a string attribute (NULL: none), at path. */
static void
write_exr(const fixture *fx, const char *path, const char *comments)
{
	static float depth[W * H];
	tx_chan ch[] = {
		{ "ViewLayer.Combined.A", 1, fx->a },
		{ "ViewLayer.Depth.Z", 0, depth },
		{ "ViewLayer.Normal.X", 0, fx->nx },
		{ "ViewLayer.Normal.Y", 0, fx->ny },
		{ "ViewLayer.Normal.Z", 0, fx->nz },
	};
	tx_part p = { NULL, ch, 5, { 0, 0, 0, 0 }, EXR_COMPRESSION_ZIP, 0, 0, 0, 0 };

	assert_int_equal(tx_write_any(path, W, H, &p, 1, EXR_TILE_ONE_LEVEL,
				      NULL, NULL, 0, comments), 0);
}

static int
setup(void **state)
{
	fixture *fx = calloc(1, sizeof *fx);
	lb_image *img = tu_sphere_normals(W, H, 0.9);
	lb_raster *r = lb_raster_from_image(img, 16, NULL);
	lb_error err;

	assert_non_null(fx);
	assert_non_null(r);
	snprintf(fx->dir, sizeof fx->dir, "/tmp/lb-test-map.XXXXXX");
	assert_non_null(mkdtemp(fx->dir));
	make_sphere(fx, img);
	assert_int_equal(lb_png_encode(r, 1, &fx->png, &fx->png_len, &err), 0);
	lb_raster_free(r);
	lb_image_free(img);
	path_in(fx, fx->png_path, sizeof fx->png_path, "sphere.png");
	tu_put_file(fx->png_path, fx->png, fx->png_len);
	path_in(fx, fx->exr_path, sizeof fx->exr_path, "sphere.exr");
	write_exr(fx, fx->exr_path, NULL);
	assert_int_equal(lb_file_read(fx->exr_path, 1 << 24, &fx->exr,
				      &fx->exr_len, &err), 0);
	*state = fx;
	return 0;
}

static int
teardown(void **state)
{
	fixture *fx = *state;

	tu_rm_rf(fx->dir);
	free(fx->png);
	free(fx->exr);
	free(fx);
	return 0;
}

/* err is (code, field, message). */
static void
assert_err(const lb_error *err, lb_errcode code, const char *field,
	   const char *msg)
{
	if (err->code != code || strcmp(err->field, field) != 0 ||
	    strcmp(err->msg, msg) != 0)
		fail_msg("error %d [%s] \"%s\", expected %d [%s] \"%s\"",
			 err->code, err->field, err->msg, code, field, msg);
}

#define UNKNOWN_MSG "not a PNG or OpenEXR file (unknown signature)"

/* ---- in memory ---- */

static void
test_sniff_and_mime(void **state)
{
	fixture *fx = *state;
	static const unsigned char gif[] = "GIF89a\x01\x00\x01\x00";

	assert_int_equal(lb_map_sniff(fx->png, fx->png_len), LB_MAP_PNG);
	assert_int_equal(lb_map_sniff(fx->exr, fx->exr_len), LB_MAP_EXR);
	/* the magic numbers alone decide, whatever follows */
	assert_int_equal(lb_map_sniff(fx->png, 8), LB_MAP_PNG);
	assert_int_equal(lb_map_sniff(fx->exr, 4), LB_MAP_EXR);
	/* one byte short of either, other formats, nothing */
	assert_int_equal(lb_map_sniff(fx->png, 7), LB_MAP_UNKNOWN);
	assert_int_equal(lb_map_sniff(fx->exr, 3), LB_MAP_UNKNOWN);
	assert_int_equal(lb_map_sniff(gif, sizeof gif - 1), LB_MAP_UNKNOWN);
	assert_int_equal(lb_map_sniff(NULL, 100), LB_MAP_UNKNOWN);
	assert_int_equal(lb_map_sniff(fx->png, 0), LB_MAP_UNKNOWN);

	assert_string_equal(lb_map_mime(LB_MAP_PNG), "image/png");
	assert_string_equal(lb_map_mime(LB_MAP_EXR), "image/x-exr");
	assert_null(lb_map_mime(LB_MAP_UNKNOWN));
}

static void
test_probe(void **state)
{
	fixture *fx = *state;
	int w = 0, h = 0;
	lb_error err;

	assert_int_equal(lb_map_probe(fx->png, fx->png_len, 0, NULL, &w, &h,
				      &err), 0);
	assert_int_equal(w, W);
	assert_int_equal(h, H);
	w = h = 0;
	assert_int_equal(lb_map_probe(fx->exr, fx->exr_len, 0, NULL, &w, &h,
				      &err), 0);
	assert_int_equal(w, W);
	assert_int_equal(h, H);
	/* a layer named, in full or by its last part */
	assert_int_equal(lb_map_probe(fx->exr, fx->exr_len, 0, "ViewLayer.Normal",
				      &w, &h, &err), 0);
	assert_int_equal(lb_map_probe(fx->exr, fx->exr_len, 0, "Normal", &w, &h,
				      &err), 0);
	/* a PNG has no layers: the name is not looked at */
	assert_int_equal(lb_map_probe(fx->png, fx->png_len, 0, "Nope", &w, &h,
				      &err), 0);

	/* a missing layer lists those the file has */
	assert_int_equal(lb_map_probe(fx->exr, fx->exr_len, 0, "Nope", &w, &h,
				      &err), -1);
	assert_err(&err, LB_EFORMAT, "guide.layer",
		   "no layer \"Nope\" (layers: ViewLayer.Combined, ViewLayer.Depth, ViewLayer.Normal)");
	/* over max_pixels, either format */
	assert_int_equal(lb_map_probe(fx->png, fx->png_len, W * H - 1, NULL, &w,
				      &h, &err), -1);
	assert_err(&err, LB_ELIMIT, "",
		   "PNG is 40x30 = 1200 pixels, over the limit of 1199");
	assert_int_equal(lb_map_probe(fx->exr, fx->exr_len, W * H - 1, NULL, &w,
				      &h, &err), -1);
	assert_err(&err, LB_ELIMIT, "",
		   "image is 40x30, over the limit of 1199 pixels");
	/* neither */
	assert_int_equal(lb_map_probe("BM....", 6, 0, NULL, &w, &h, &err), -1);
	assert_err(&err, LB_EFORMAT, "", UNKNOWN_MSG);
	assert_int_equal(lb_map_probe(NULL, 0, 0, NULL, &w, &h, &err), -1);
	assert_err(&err, LB_EFORMAT, "", UNKNOWN_MSG);
}

/* The PNG (packed, 16-bit) and the EXR (signed floats) decode to the same
 * guide: the sphere, within the PNG's quantisation. */
static void
test_decode_guide_both_formats(void **state)
{
	fixture *fx = *state;
	lb_spec spec;
	lb_error err;
	lb_guide *gp, *ge;
	int fg = 0;

	lb_spec_init(&spec);
	gp = lb_map_decode_guide(fx->png, fx->png_len, 0, &spec, 0, &err);
	if (gp == NULL)
		fail_msg("PNG: %s", err.msg);
	ge = lb_map_decode_guide(fx->exr, fx->exr_len, 0, &spec, 0, &err);
	if (ge == NULL)
		fail_msg("EXR: %s", err.msg);
	assert_int_equal(gp->w, W);
	assert_int_equal(ge->w, W);
	assert_int_equal(gp->h, H);
	assert_int_equal(ge->h, H);
	assert_true(gp->has_alpha && ge->has_alpha);
	for (int i = 0; i < W * H; i++) {
		assert_true(gp->alpha[i] == fx->a[i]);
		assert_true(ge->alpha[i] == fx->a[i]);
		if (fx->a[i] == 0)
			continue;
		fg++;
		/* the sphere's samples are 16-bit, and guides unit length */
		tu_assert_near(ge->n[i * 3 + 0], fx->nx[i], 1e-4);
		tu_assert_near(ge->n[i * 3 + 1], fx->ny[i], 1e-4);
		tu_assert_near(ge->n[i * 3 + 2], fx->nz[i], 1e-4);
		for (int k = 0; k < 3; k++)
			tu_assert_near(gp->n[i * 3 + k], ge->n[i * 3 + k], 1e-4);
	}
	assert_true(fg > 500);	/* pi 13.5^2 = 573 */
	/* a straight map stays straight under guide.alpha auto */
	assert_int_equal(gp->stats.unpremultiplied, 0);
	assert_int_equal(ge->stats.unpremultiplied, 0);
	lb_guide_free(gp);
	lb_guide_free(ge);

	/* guide.alpha premultiplied is said so (the sphere's alpha is 0 or 1,
	 * so the normals stay) */
	spec.map_alpha = LB_ALPHA_PREMULTIPLIED;
	gp = lb_map_decode_guide(fx->png, fx->png_len, 0, &spec, 0, &err);
	assert_non_null(gp);
	assert_int_equal(gp->stats.unpremultiplied, 1);
	lb_guide_free(gp);
	spec.map_alpha = LB_ALPHA_AUTO;

	/* guide.layer picks the EXR layer; a missing one is the probe's error */
	snprintf(spec.layer, sizeof spec.layer, "Depth");
	assert_null(lb_map_decode_guide(fx->exr, fx->exr_len, 0, &spec, 0, &err));
	assert_err(&err, LB_EFORMAT, "guide.layer",
		   "no layer \"Depth\" (layers: ViewLayer.Combined, ViewLayer.Depth, ViewLayer.Normal)");
	spec.layer[0] = '\0';
	assert_null(lb_map_decode_guide("JFIF....", 8, 0, &spec, 0, &err));
	assert_err(&err, LB_EFORMAT, "", UNKNOWN_MSG);
}

/* g and h hold the same guide, bit for bit. */
static void
assert_same_guide(const lb_guide *g, const lb_guide *h, const char *what)
{
	size_t n = (size_t)g->w * g->h;

	if (g->w != h->w || g->h != h->h || g->nfg != h->nfg ||
	    g->has_alpha != h->has_alpha ||
	    memcmp(g->n, h->n, n * 3 * sizeof *g->n) != 0 ||
	    memcmp(g->alpha, h->alpha, n * sizeof *g->alpha) != 0 ||
	    memcmp(g->fg, h->fg, g->nfg * sizeof *g->fg) != 0 ||
	    memcmp(&g->stats, &h->stats, sizeof g->stats) != 0)
		fail_msg("%s: not the guide of one thread", what);
}

/* A map decoded on 2 and 3 threads (the EXR's 3 chunks of 16 lines
 * shared out; a PNG on the caller's) is the guide of one thread, from
 * memory and from a file, and a damaged file's error is one thread's. */
static void
test_decode_guide_threads(void **state)
{
	fixture *fx = *state;
	lb_spec spec;
	lb_error err, err1;
	char cut[128], what[64];
	lb_guide *g1, *g;

	lb_spec_init(&spec);
	for (int png = 0; png < 2; png++) {
		const unsigned char *buf = png ? fx->png : fx->exr;
		size_t len = png ? fx->png_len : fx->exr_len;

		g1 = lb_map_decode_guide(buf, len, 0, &spec, 0, &err);
		assert_non_null(g1);
		for (int t = 2; t <= 3; t++) {
			snprintf(what, sizeof what, "%s, %d threads",
				 png ? "PNG" : "EXR", t);
			g = lb_map_decode_guide_threads(buf, len, 0, &spec, 0, t, &err);
			if (g == NULL)
				fail_msg("%s: %s", what, err.msg);
			assert_same_guide(g1, g, what);
			lb_guide_free(g);
			g = lb_map_read_guide_threads(png ? fx->png_path : fx->exr_path,
						      0, &spec, 0, t, &err);
			if (g == NULL)
				fail_msg("%s, file: %s", what, err.msg);
			assert_same_guide(g1, g, what);
			lb_guide_free(g);
		}
		lb_guide_free(g1);
	}
	/* the last chunk cut short */
	path_in(fx, cut, sizeof cut, "cut.exr");
	tu_put_file(cut, fx->exr, fx->exr_len - 40);
	assert_null(lb_map_read_guide(cut, 0, &spec, 0, &err1));
	assert_true(strstr(err1.msg, cut) != NULL);
	for (int t = 2; t <= 3; t++) {
		assert_null(lb_map_read_guide_threads(cut, 0, &spec, 0, t, &err));
		assert_err(&err, err1.code, err1.field, err1.msg);
	}
}

static void
test_decode_position(void **state)
{
	fixture *fx = *state;
	float px[W * H], py[W * H], pz[W * H];
	tx_chan pch[] = {
		{ "ViewLayer.P.X", 0, px },
		{ "ViewLayer.P.Y", 0, py },
		{ "ViewLayer.P.Z", 0, pz },
	};
	tx_chan zch[] = { { "Depth.Z", 0, pz } };
	tx_part p = { NULL, pch, 3, { 0, 0, 0, 0 }, EXR_COMPRESSION_NONE, 0, 0, 0, 0 };
	char path[128];
	unsigned char *buf;
	size_t len;
	lb_error err;
	lb_image *img;

	for (int i = 0; i < W * H; i++) {
		px[i] = (float)(i % W) - 7.5f;
		py[i] = (float)(i / W) * 0.25f;
		pz[i] = -3.0f - (float)i;
	}
	/* no *.Position: the layer P, no alpha: three channels as stored */
	path_in(fx, path, sizeof path, "p.exr");
	assert_int_equal(tx_write(path, W, H, &p, 1), 0);
	assert_int_equal(lb_file_read(path, 1 << 24, &buf, &len, &err), 0);
	img = lb_map_decode_position(buf, len, 0, &err);
	free(buf);
	if (img == NULL)
		fail_msg("%s", err.msg);
	assert_int_equal(img->c, 3);
	for (int i = 0; i < W * H; i++) {
		assert_true(img->px[i * 3 + 0] == px[i]);
		assert_true(img->px[i * 3 + 1] == py[i]);
		assert_true(img->px[i * 3 + 2] == pz[i]);
	}
	lb_image_free(img);

	/* a PNG: its samples in [0, 1], alpha the fourth */
	img = lb_map_decode_position(fx->png, fx->png_len, 0, &err);
	assert_non_null(img);
	assert_int_equal(img->c, 4);
	assert_true(img->px[(H / 2 * W + W / 2) * 4 + 3] == 1.0f);
	lb_image_free(img);

	/* neither Position, P nor R, G, B: the last name's error */
	p.ch = zch;
	p.nch = 1;
	path_in(fx, path, sizeof path, "z.exr");
	assert_int_equal(tx_write(path, W, H, &p, 1), 0);
	assert_int_equal(lb_file_read(path, 1 << 24, &buf, &len, &err), 0);
	assert_null(lb_map_decode_position(buf, len, 0, &err));
	free(buf);
	assert_err(&err, LB_EFORMAT, "guide.layer",
		   "no normal layer (*.Normal, Normal, N or R,G,B; layers: Depth); name one in guide.layer");
	/* a limit is not a missing layer: said at once */
	assert_null(lb_map_decode_position(fx->exr, fx->exr_len, 100, &err));
	assert_err(&err, LB_ELIMIT, "",
		   "image is 40x30, over the limit of 100 pixels");
	assert_null(lb_map_decode_position("GIF89a", 6, 0, &err));
	assert_err(&err, LB_EFORMAT, "", UNKNOWN_MSG);
}

static void
test_verify(void **state)
{
	fixture *fx = *state;
	lb_map_format f = LB_MAP_UNKNOWN;
	unsigned char *more;
	lb_error err;

	assert_int_equal(lb_map_verify(fx->png, fx->png_len, 0, &f, &err), 0);
	assert_int_equal(f, LB_MAP_PNG);
	assert_int_equal(lb_map_verify(fx->exr, fx->exr_len, 0, &f, &err), 0);
	assert_int_equal(f, LB_MAP_EXR);
	assert_int_equal(lb_map_verify(fx->exr, fx->exr_len, 0, NULL, &err), 0);

	/* cut short: the format is known, the data is not whole */
	assert_int_equal(lb_map_verify(fx->png, fx->png_len - 20, 0, &f, &err), -1);
	assert_int_equal(f, LB_MAP_PNG);
	assert_int_equal(err.code, LB_EFORMAT);
	assert_non_null(strstr(err.msg, "truncated PNG data"));
	assert_int_equal(lb_map_verify(fx->exr, fx->exr_len - 20, 0, &f, &err), -1);
	assert_int_equal(f, LB_MAP_EXR);
	assert_int_equal(err.code, LB_EFORMAT);
	assert_non_null(strstr(err.msg, "lies outside the file"));
	assert_non_null(strstr(err.msg, "a truncated or damaged OpenEXR file"));

	/* bytes after the EXR's last chunk */
	more = calloc(1, fx->exr_len + 100);
	assert_non_null(more);
	memcpy(more, fx->exr, fx->exr_len);
	assert_int_equal(lb_map_verify(more, fx->exr_len + 100, 0, &f, &err), -1);
	assert_int_equal(err.code, LB_EFORMAT);
	assert_string_equal(err.field, "exr.trailing");
	free(more);

	/* over max_pixels, and neither format */
	assert_int_equal(lb_map_verify(fx->png, fx->png_len, 1000, &f, &err), -1);
	assert_err(&err, LB_ELIMIT, "",
		   "PNG is 40x30 = 1200 pixels, over the limit of 1000");
	assert_int_equal(lb_map_verify("RIFF....WEBP", 12, 0, &f, &err), -1);
	assert_int_equal(f, LB_MAP_UNKNOWN);
	assert_err(&err, LB_EFORMAT, "", UNKNOWN_MSG);
}

/* ---- files ---- */

static void
test_read_files(void **state)
{
	fixture *fx = *state;
	char path[128], want[256];
	lb_spec spec;
	lb_error err;
	lb_guide *g;
	lb_image *img;

	lb_spec_init(&spec);
	g = lb_map_read_guide(fx->exr_path, 0, &spec, 0, &err);
	if (g == NULL)
		fail_msg("%s", err.msg);
	assert_int_equal(g->w, W);
	lb_guide_free(g);
	img = lb_map_read_position(fx->png_path, 0, &err);
	assert_non_null(img);
	assert_int_equal(img->w, W);
	lb_image_free(img);

	/* errors name the file */
	path_in(fx, path, sizeof path, "missing.exr");
	assert_null(lb_map_read_guide(path, 0, &spec, 0, &err));
	snprintf(want, sizeof want, "cannot open %s: No such file or directory",
		 path);
	assert_err(&err, LB_EIO, "", want);
	assert_null(lb_map_read_position(path, 0, &err));
	assert_err(&err, LB_EIO, "", want);
	path_in(fx, path, sizeof path, "notes.txt");
	tu_put_file(path, "normals, honest", 15);
	assert_null(lb_map_read_guide(path, 0, &spec, 0, &err));
	snprintf(want, sizeof want, "%s: " UNKNOWN_MSG, path);
	assert_err(&err, LB_EFORMAT, "", want);
	assert_null(lb_map_read_position(path, 0, &err));
	assert_err(&err, LB_EFORMAT, "", want);
	assert_null(lb_map_read_guide(fx->png_path, 100, &spec, 0, &err));
	snprintf(want, sizeof want,
		 "%s: PNG is 40x30 = 1200 pixels, over the limit of 100",
		 fx->png_path);
	assert_err(&err, LB_ELIMIT, "", want);
}

/* The exemplar's normal map: exemplar_guide's conventions, not the
 * frames' guide, and errors naming exemplar_normals (and the file). */
static void
test_exemplar_guide(void **state)
{
	fixture *fx = *state;
	char path[128], want[320];
	lb_spec spec;
	lb_error err;
	lb_guide *g, *gf;
	static double turn[1][16] = { {
		0, -1, 0, 0,
		1, 0, 0, 0,
		0, 0, 1, 0,
		0, 0, 0, 1 } };

	lb_spec_init(&spec);
	/* the frames' guide says y down and a layer the file lacks: the
	 * exemplar's map does not read them */
	spec.flip_y = 1;
	snprintf(spec.layer, sizeof spec.layer, "Depth");
	g = lb_map_decode_exemplar_guide(fx->exr, fx->exr_len, 0, &spec, &err);
	if (g == NULL)
		fail_msg("%s", err.msg);
	for (int i = 0; i < W * H; i++)
		if (fx->a[i] > 0)
			tu_assert_near(g->n[i * 3 + 1], fx->ny[i], 1e-4);
	lb_guide_free(g);

	/* exemplar_guide.y down flips y; .z away flips z */
	spec.ex_flip_y = 1;
	spec.ex_flip_z = 1;
	g = lb_map_read_exemplar_guide(fx->png_path, 0, &spec, &err);
	if (g == NULL)
		fail_msg("%s", err.msg);
	for (int i = 0; i < W * H; i++) {
		if (fx->a[i] == 0)
			continue;
		tu_assert_near(g->n[i * 3 + 0], fx->nx[i], 1e-4);
		tu_assert_near(g->n[i * 3 + 1], -fx->ny[i], 1e-4);
		tu_assert_near(g->n[i * 3 + 2], -fx->nz[i], 1e-4);
	}
	lb_guide_free(g);
	spec.ex_flip_y = spec.ex_flip_z = 0;

	/* world space through its own camera (a quarter turn about z),
	 * as the frames' guide would with the same matrix */
	spec.ex_space = LB_SPACE_WORLD;
	spec.ex_camera = turn;
	spec.n_ex_camera = 1;
	g = lb_map_decode_exemplar_guide(fx->png, fx->png_len, 0, &spec, &err);
	assert_non_null(g);
	spec.space = LB_SPACE_WORLD;
	spec.camera = turn;
	spec.n_camera = 1;
	spec.flip_y = 0;
	spec.layer[0] = '\0';
	gf = lb_map_decode_guide(fx->png, fx->png_len, 0, &spec, 0, &err);
	assert_non_null(gf);
	assert_memory_equal(g->n, gf->n, sizeof(float) * 3 * W * H);
	for (int i = 0; i < W * H; i++)
		if (fx->a[i] > 0)
			tu_assert_near(g->n[i * 3 + 0], fx->ny[i], 1e-4);
	lb_guide_free(g);
	lb_guide_free(gf);
	spec.camera = NULL;
	spec.n_camera = 0;
	spec.space = LB_SPACE_VIEW;
	spec.ex_camera = NULL;
	spec.n_ex_camera = 0;
	spec.ex_space = LB_SPACE_VIEW;

	/* errors: the field, and the exemplar_guide key to change */
	snprintf(spec.ex_layer, sizeof spec.ex_layer, "Depth");
	assert_null(lb_map_decode_exemplar_guide(fx->exr, fx->exr_len, 0, &spec,
						 &err));
	assert_err(&err, LB_EFORMAT, "exemplar_normals",
		   "exemplar_normals: no layer \"Depth\" (layers: ViewLayer.Combined, ViewLayer.Depth, ViewLayer.Normal)");
	assert_int_equal(err.field_id, LB_FIELD_ID(exemplar_normals));
	spec.ex_layer[0] = '\0';
	assert_null(lb_map_decode_exemplar_guide("JFIF....", 8, 0, &spec, &err));
	assert_err(&err, LB_EFORMAT, "exemplar_normals",
		   "exemplar_normals: " UNKNOWN_MSG);
	path_in(fx, path, sizeof path, "notes.txt");
	tu_put_file(path, "normals, honest", 15);
	assert_null(lb_map_read_exemplar_guide(path, 0, &spec, &err));
	snprintf(want, sizeof want, "exemplar_normals: %s: " UNKNOWN_MSG, path);
	assert_err(&err, LB_EFORMAT, "exemplar_normals", want);
	path_in(fx, path, sizeof path, "missing.png");
	assert_null(lb_map_read_exemplar_guide(path, 0, &spec, &err));
	snprintf(want, sizeof want,
		 "exemplar_normals: cannot open %s: No such file or directory", path);
	assert_err(&err, LB_EIO, "exemplar_normals", want);
	/* a camera without rotation is named as exemplar_guide's */
	spec.ex_space = LB_SPACE_WORLD;
	spec.ex_camera = (double (*)[16])calloc(1, sizeof *spec.ex_camera);
	assert_non_null(spec.ex_camera);
	spec.n_ex_camera = 1;
	assert_null(lb_map_decode_exemplar_guide(fx->png, fx->png_len, 0, &spec,
						 &err));
	assert_err(&err, LB_EINVAL, "exemplar_normals",
		   "exemplar_normals: exemplar_guide.camera: the matrix has no rotation (column 0 is zero)");
	lb_spec_free(&spec);
}

/* A picture that is no normal map (here a colour ramp, as a photograph
 * or the painting itself would be) is refused as the exemplar's map,
 * where a frame's map only gets a warning; the conventions' warnings name
 * exemplar_guide's keys. */
static void
test_exemplar_not_normals(void **state)
{
	fixture *fx = *state;
	lb_raster *r = lb_raster_new(W, H, 3, 8, NULL);
	unsigned char *png;
	size_t len;
	char text[1024];
	lb_spec spec;
	lb_error err;
	lb_guide *g;

	assert_non_null(r);
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++) {
			unsigned char *p = r->data + (size_t)y * r->stride + x * 3;

			p[0] = (unsigned char)(40 + x * 4);
			p[1] = (unsigned char)(60 + y * 5);
			p[2] = 90;
		}
	assert_int_equal(lb_png_encode(r, 1, &png, &len, &err), 0);
	lb_raster_free(r);
	lb_spec_init(&spec);
	g = lb_map_decode_guide(png, len, 0, &spec, 0, &err);
	assert_non_null(g);	/* a frame's map: decoded, warned about */
	lb_guide_free(g);
	assert_null(lb_map_decode_exemplar_guide(png, len, 0, &spec, &err));
	assert_int_equal(err.code, LB_EFORMAT);
	assert_string_equal(err.field, "exemplar_normals");
	if (strstr(err.msg, "exemplar_normals: ") != err.msg ||
	    strstr(err.msg, "not a normal map (check the inputs, exemplar_guide.encoding)") == NULL)
		fail_msg("%s", err.msg);
	free(png);

	/* the sphere read with y down: the key to change is exemplar_guide.y */
	spec.ex_flip_y = 1;
	g = lb_map_decode_exemplar_guide(fx->png, fx->png_len, 0, &spec, &err);
	assert_non_null(g);
	assert_int_equal(lb_map_exemplar_warnings(g, &spec, text, sizeof text), 1);
	assert_string_equal(text, "the normals' y points into the figure at its silhouette: the map looks DirectX-style; set exemplar_guide.y to up");
	lb_guide_free(g);
	spec.ex_flip_y = 0;
	g = lb_map_decode_exemplar_guide(fx->png, fx->png_len, 0, &spec, &err);
	assert_int_equal(lb_map_exemplar_warnings(g, &spec, text, sizeof text), 0);
	assert_string_equal(text, "");
	lb_guide_free(g);
}

/* A map file's size from its header (the daemon's recovery and the checks
 * of a submission use it), and every error naming the file. */
static void
test_file_info(void **state)
{
	fixture *fx = *state;
	char path[128], want[512];
	char *note = malloc(200001);
	int w = 0, h = 0;
	lb_spec spec;
	lb_error err;
	struct stat st;

	lb_spec_init(&spec);
	assert_int_equal(lb_map_file_info(fx->png_path, &spec, 0, &w, &h, &err), 0);
	assert_int_equal(w, W);
	assert_int_equal(h, H);
	w = h = 0;
	assert_int_equal(lb_map_file_info(fx->exr_path, NULL, 0, &w, &h, &err), 0);
	assert_int_equal(w, W);
	assert_int_equal(h, H);

	/* a header longer than 64 KiB (a 200 KB string attribute) */
	assert_non_null(note);
	memset(note, 'n', 200000);
	note[200000] = '\0';
	path_in(fx, path, sizeof path, "long_header.exr");
	write_exr(fx, path, note);
	free(note);
	assert_int_equal(stat(path, &st), 0);
	assert_true(st.st_size > 200000);
	w = h = 0;
	assert_int_equal(lb_map_file_info(path, &spec, 0, &w, &h, &err), 0);
	assert_int_equal(w, W);
	assert_int_equal(h, H);

	/* the spec's layer, and a missing one with the file's layers */
	snprintf(spec.layer, sizeof spec.layer, "ViewLayer.Normal");
	assert_int_equal(lb_map_file_info(fx->exr_path, &spec, 0, &w, &h, &err), 0);
	snprintf(spec.layer, sizeof spec.layer, "Nope");
	assert_int_equal(lb_map_file_info(fx->exr_path, &spec, 0, &w, &h, &err), -1);
	snprintf(want, sizeof want,
		 "%s: no layer \"Nope\" (layers: ViewLayer.Combined, ViewLayer.Depth, ViewLayer.Normal)",
		 fx->exr_path);
	assert_err(&err, LB_EFORMAT, "guide.layer", want);
	spec.layer[0] = '\0';

	/* over max_pixels */
	assert_int_equal(lb_map_file_info(fx->exr_path, &spec, 1000, &w, &h,
					  &err), -1);
	snprintf(want, sizeof want,
		 "%s: image is 40x30, over the limit of 1000 pixels",
		 fx->exr_path);
	assert_err(&err, LB_ELIMIT, "", want);
	assert_int_equal(lb_map_file_info(fx->png_path, &spec, 1000, &w, &h,
					  &err), -1);
	snprintf(want, sizeof want,
		 "%s: PNG is 40x30 = 1200 pixels, over the limit of 1000",
		 fx->png_path);
	assert_err(&err, LB_ELIMIT, "", want);

	/* a cut EXR header: the library's reason, the file named */
	path_in(fx, path, sizeof path, "cut.exr");
	tu_put_file(path, fx->exr, 100);
	assert_int_equal(lb_map_file_info(path, &spec, 0, &w, &h, &err), -1);
	assert_int_equal(err.code, LB_EFORMAT);
	snprintf(want, sizeof want, "%s: OpenEXR header: ", path);
	if (strncmp(err.msg, want, strlen(want)) != 0)
		fail_msg("\"%s\" does not start with \"%s\"", err.msg, want);

	/* neither format, empty, missing, a folder */
	path_in(fx, path, sizeof path, "map.tif");
	tu_put_file(path, "II*\0 a TIFF, not a map", 22);
	assert_int_equal(lb_map_file_info(path, &spec, 0, &w, &h, &err), -1);
	snprintf(want, sizeof want, "%s: " UNKNOWN_MSG, path);
	assert_err(&err, LB_EFORMAT, "", want);
	path_in(fx, path, sizeof path, "empty.png");
	tu_put_file(path, "", 0);
	assert_int_equal(lb_map_file_info(path, &spec, 0, &w, &h, &err), -1);
	snprintf(want, sizeof want, "%s: " UNKNOWN_MSG, path);
	assert_err(&err, LB_EFORMAT, "", want);
	path_in(fx, path, sizeof path, "gone.exr");
	assert_int_equal(lb_map_file_info(path, &spec, 0, &w, &h, &err), -1);
	snprintf(want, sizeof want, "cannot open %s: No such file or directory",
		 path);
	assert_err(&err, LB_EIO, "", want);
	assert_int_equal(lb_map_file_info(fx->dir, &spec, 0, &w, &h, &err), -1);
	snprintf(want, sizeof want, "cannot read %s: it is a folder", fx->dir);
	assert_err(&err, LB_EIO, "", want);
}

/* An EXR that OpenImageIO wrote (layer "N", half, ZIP): its size from the
 * file, and its normals decoded. Skipped without Debian's python3 with
 * python3-openimageio and python3-numpy. */
static void
test_file_info_oiio(void **state)
{
	fixture *fx = *state;
	char path[128], cmd[1024];
	int w = 0, h = 0;
	lb_spec spec;
	lb_error err;
	lb_guide *g;

	path_in(fx, path, sizeof path, "oiio.exr");
	snprintf(cmd, sizeof cmd,
		 "/usr/bin/python3 -c '"
		 "import sys, numpy as np, OpenImageIO as oiio\n"
		 "s = oiio.ImageSpec(37, 21, 4, \"half\")\n"
		 "s.channelnames = (\"N.X\", \"N.Y\", \"N.Z\", \"A\")\n"
		 "s.attribute(\"compression\", \"zip\")\n"
		 "b = oiio.ImageBuf(s)\n"
		 "a = np.zeros((21, 37, 4), dtype=np.float32)\n"
		 "a[..., 0] = 0.6; a[..., 2] = 0.8; a[..., 3] = 1\n"
		 "b.set_pixels(oiio.ROI(), a)\n"
		 "sys.exit(0 if b.write(sys.argv[1]) else 1)' %s 2>/dev/null",
		 path);
	if (system(cmd) != 0) {
		printf("skip: /usr/bin/python3 with OpenImageIO and numpy (python3-openimageio, python3-numpy) did not write %s\n",
		       path);
		skip();
	}
	lb_spec_init(&spec);
	assert_int_equal(lb_map_file_info(path, &spec, 0, &w, &h, &err), 0);
	assert_int_equal(w, 37);
	assert_int_equal(h, 21);
	g = lb_map_read_guide(path, 0, &spec, 0, &err);
	if (g == NULL)
		fail_msg("%s", err.msg);
	tu_assert_near(g->n[(10 * 37 + 5) * 3 + 0], 0.6, 1e-3);
	tu_assert_near(g->n[(10 * 37 + 5) * 3 + 1], 0.0, 1e-3);
	tu_assert_near(g->n[(10 * 37 + 5) * 3 + 2], 0.8, 1e-3);
	lb_guide_free(g);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup_teardown(test_sniff_and_mime, setup, teardown),
		cmocka_unit_test_setup_teardown(test_probe, setup, teardown),
		cmocka_unit_test_setup_teardown(test_decode_guide_both_formats,
						setup, teardown),
		cmocka_unit_test_setup_teardown(test_decode_guide_threads, setup,
						teardown),
		cmocka_unit_test_setup_teardown(test_decode_position, setup,
						teardown),
		cmocka_unit_test_setup_teardown(test_verify, setup, teardown),
		cmocka_unit_test_setup_teardown(test_read_files, setup, teardown),
		cmocka_unit_test_setup_teardown(test_exemplar_guide, setup,
						teardown),
		cmocka_unit_test_setup_teardown(test_exemplar_not_normals, setup,
						teardown),
		cmocka_unit_test_setup_teardown(test_file_info, setup, teardown),
		cmocka_unit_test_setup_teardown(test_file_info_oiio, setup,
						teardown),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
