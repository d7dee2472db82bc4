/* OpenEXR input (src/io/exr*.c, src/io/map.c): files written here with
 * OpenEXRCore itself, in every storage, type and compression, read back
 * into guides and compared with the normals they were made from. */
#include "testutil.h"

#include <libdeflate.h>

#include "../exr_write.h"
#include "core/clock.h"
#include "core/guide.h"
#include "io/exr.h"
#include "io/exr_int.h"
#include "io/file.h"
#include "io/map.h"

#define W 48
#define H 40

/* The analytic sphere of a W x H frame, signed, with its coverage. */
typedef struct sphere {
	float nx[W * H], ny[W * H], nz[W * H], a[W * H];
} sphere;

static void
make_sphere(sphere *s)
{
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++) {
			double u = (x + 0.5) / W * 2 - 1, v = 1 - (y + 0.5) / H * 2;
			double d = u * u + v * v;
			int i = y * W + x;

			s->nx[i] = s->ny[i] = s->nz[i] = s->a[i] = 0;
			if (d >= 0.9)
				continue;
			s->nx[i] = (float)u;
			s->ny[i] = (float)v;
			s->nz[i] = (float)sqrt(1 - d);
			s->a[i] = 1;
		}
}

typedef struct fixture {
	char dir[64];
	sphere s;
} fixture;

static int
setup(void **state)
{
	fixture *fx = calloc(1, sizeof *fx);

	snprintf(fx->dir, sizeof fx->dir, "/tmp/lbexr.XXXXXX");
	assert_non_null(mkdtemp(fx->dir));
	make_sphere(&fx->s);
	*state = fx;
	return 0;
}

static int
teardown(void **state)
{
	fixture *fx = *state;

	tu_rm_rf(fx->dir);
	free(fx);
	return 0;
}

/* Write parts to DIR/name and read the file back into memory. */
static unsigned char *
write_read(fixture *fx, const char *name, int w, int h, const tx_part *p,
	   int np, size_t *len)
{
	char path[128];
	unsigned char *buf = NULL;
	lb_error err;
	int rv;

	snprintf(path, sizeof path, "%s/%s", fx->dir, name);
	rv = tx_write(path, w, h, p, np);
	if (rv == EXR_ERR_FEATURE_NOT_IMPLEMENTED)
		return NULL;
	assert_int_equal(rv, 0);
	assert_int_equal(lb_file_read(path, 1 << 28, &buf, len, &err), 0);
	return buf;
}

/* A Blender-style view layer: ViewLayer.Normal.XYZ, Combined.RGBA, Depth. */
static unsigned char *
blender_file(fixture *fx, exr_compression_t comp, int half, int tiled,
	     size_t *len)
{
	static float zero[W * H], depth[W * H];
	tx_chan ch[] = {
		{ "ViewLayer.Combined.A", half, fx->s.a },
		{ "ViewLayer.Combined.B", half, zero },
		{ "ViewLayer.Combined.G", half, zero },
		{ "ViewLayer.Combined.R", half, zero },
		{ "ViewLayer.Depth.Z", 0, depth },
		{ "ViewLayer.Normal.X", half, fx->s.nx },
		{ "ViewLayer.Normal.Y", half, fx->s.ny },
		{ "ViewLayer.Normal.Z", half, fx->s.nz },
	};
	tx_part p = { NULL, ch, 8, { 0, 0, 0, 0 }, comp, tiled, 16, 16, 0 };

	return write_read(fx, "blender.exr", W, H, &p, 1, len);
}

/* Every foreground normal within eps of the sphere's, the rest background. */
static void
assert_sphere(const lb_guide *g, const sphere *s, double eps)
{
	assert_int_equal(g->w, W);
	assert_int_equal(g->h, H);
	for (int i = 0; i < W * H; i++) {
		if (s->a[i] == 0) {
			if (g->alpha[i] != 0)
				fail_msg("pixel %d: background became foreground", i);
			continue;
		}
		if (g->alpha[i] != 1)
			fail_msg("pixel %d: alpha %g", i, g->alpha[i]);
		tu_assert_near(g->n[i * 3 + 0], s->nx[i], eps);
		tu_assert_near(g->n[i * 3 + 1], s->ny[i], eps);
		tu_assert_near(g->n[i * 3 + 2], s->nz[i], eps);
	}
}

/* A Blender file: its view layer's Normal and the Combined alpha chosen,
 * signed values read as they are. */
static void
test_blender_layer(void **state)
{
	fixture *fx = *state;
	size_t len;
	unsigned char *buf = blender_file(fx, EXR_COMPRESSION_ZIP, 1, 0, &len);
	lb_exr_info info;
	lb_error err;
	lb_guide *g;

	assert_true(lb_exr_is(buf, len));
	assert_int_equal(lb_map_sniff(buf, len), LB_MAP_EXR);
	g = lb_exr_decode_guide(buf, len, 0, NULL, NULL, &info, &err);
	if (g == NULL)
		fail_msg("%s", err.msg);
	assert_string_equal(info.layer, "ViewLayer.Normal");
	assert_string_equal(info.chan[0], "ViewLayer.Normal.X");
	assert_string_equal(info.alpha, "ViewLayer.Combined.A");
	assert_int_equal(info.w, W);
	assert_true(g->has_alpha);
	assert_sphere(g, &fx->s, 2e-3);	/* half precision */
	lb_guide_free(g);
	/* named: the full prefix and the bare layer name */
	g = lb_exr_decode_guide(buf, len, 0, "ViewLayer.Normal", NULL, &info, &err);
	assert_non_null(g);
	lb_guide_free(g);
	g = lb_exr_decode_guide(buf, len, 0, "Normal", NULL, &info, &err);
	assert_non_null(g);
	lb_guide_free(g);
	/* a layer it does not have: the message lists those it has */
	assert_null(lb_exr_decode_guide(buf, len, 0, "Position", NULL, &info, &err));
	assert_int_equal(err.code, LB_EFORMAT);
	assert_string_equal(err.msg, "no layer \"Position\" (layers: "
			    "ViewLayer.Combined, ViewLayer.Depth, ViewLayer.Normal)");
	free(buf);
}

/* Every compression the library has, half and float, scanline and tiled:
 * the same normals (lossy ones within their error). */
static void
test_compressions(void **state)
{
	fixture *fx = *state;
	static const struct {
		exr_compression_t c;
		const char *name;
		double eps;	/* on top of half precision */
	} comps[] = {
		{ EXR_COMPRESSION_NONE, "none", 0 },
		{ EXR_COMPRESSION_RLE, "rle", 0 },
		{ EXR_COMPRESSION_ZIPS, "zips", 0 },
		{ EXR_COMPRESSION_ZIP, "zip", 0 },
		{ EXR_COMPRESSION_PIZ, "piz", 0 },
		{ EXR_COMPRESSION_PXR24, "pxr24", 1e-3 },
		{ EXR_COMPRESSION_B44, "b44", 2e-2 },
		{ EXR_COMPRESSION_B44A, "b44a", 2e-2 },
		{ EXR_COMPRESSION_DWAA, "dwaa", 5e-2 },
		{ EXR_COMPRESSION_DWAB, "dwab", 5e-2 },
	};

	for (size_t k = 0; k < sizeof comps / sizeof comps[0]; k++)
		for (int v = 0; v < 4; v++) {
			int half = v & 1, tiled = v & 2;
			size_t len;
			unsigned char *buf;
			lb_exr_info info;
			lb_error err;
			lb_guide *g;

			/* all float, B44 leaves a chunk as large as it was, and
			 * the C++ library stores such a chunk raw, as we read it;
			 * OpenEXRCore 3.1.5 writes it B44's way (OpenImageIO
			 * reads that back scrambled too): B44 of float data is
			 * tested with OpenImageIO's files, test_exr_foreign.sh */
			if (!half && (comps[k].c == EXR_COMPRESSION_B44 ||
				      comps[k].c == EXR_COMPRESSION_B44A))
				continue;
			buf = blender_file(fx, comps[k].c, half, tiled, &len);
			if (buf == NULL) {
				/* OpenEXRCore 3.1 writes no DWA (the C++
				 * library does); nothing to read back */
				print_message("%s: not written by this OpenEXRCore\n",
					      comps[k].name);
				break;
			}
			g = lb_exr_decode_guide(buf, len, 0, NULL, NULL, &info, &err);

			if (g == NULL)
				fail_msg("%s %s %s: %s", comps[k].name,
					 half ? "half" : "float",
					 tiled ? "tiled" : "scanline", err.msg);
			assert_int_equal(info.tiled, tiled != 0);
			/* lossy codecs may blur the silhouette's alpha: compare
			 * the inside only */
			for (int i = 0; i < W * H; i++) {
				double e = (half ? 2e-3 : 1e-6) + comps[k].eps;

				if (fx->s.a[i] == 0 || g->alpha[i] == 0) {
					if (comps[k].eps == 0 &&
					    (fx->s.a[i] == 0) != (g->alpha[i] == 0))
						fail_msg("%s: coverage of pixel %d",
							 comps[k].name, i);
					continue;
				}
				tu_assert_near(g->n[i * 3 + 2], fx->s.nz[i], e * 4);
			}
			if (comps[k].eps == 0)
				assert_sphere(g, &fx->s, half ? 2e-3 : 1e-6);
			assert_int_equal(lb_exr_verify(buf, len, 0, NULL, &err), 0);
			lb_guide_free(g);
			free(buf);
		}
}

/* A data window inside the display window, and one hanging over it. */
static void
test_data_window(void **state)
{
	fixture *fx = *state;
	float nx[20 * 10], ny[20 * 10], nz[20 * 10];
	tx_chan ch[] = {
		{ "N.X", 0, nx }, { "N.Y", 0, ny }, { "N.Z", 0, nz },
	};
	tx_part p = { NULL, ch, 3, { 10, 5, 29, 14 }, EXR_COMPRESSION_ZIP, 0, 0, 0, 0 };
	size_t len;
	unsigned char *buf;
	lb_error err;
	lb_guide *g;

	for (int i = 0; i < 200; i++) {
		nx[i] = 0.6f;
		ny[i] = 0;
		nz[i] = 0.8f;
	}
	buf = write_read(fx, "dw.exr", W, H, &p, 1, &len);
	g = lb_exr_decode_guide(buf, len, 0, NULL, NULL, NULL, &err);
	if (g == NULL)
		fail_msg("%s", err.msg);
	assert_int_equal(g->w, W);
	assert_int_equal(g->h, H);
	assert_int_equal(g->nfg, 200);	/* no alpha: |n| > 0.5 is foreground */
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++) {
			int in = x >= 10 && x <= 29 && y >= 5 && y <= 14;

			assert_int_equal(g->alpha[y * W + x] > 0, in);
			if (in)
				tu_assert_near(g->n[(y * W + x) * 3], 0.6, 1e-6);
		}
	lb_guide_free(g);
	free(buf);
	/* over the edge: only the part inside the display window counts */
	p.dw[0] = -5;
	p.dw[2] = 14;
	p.dw[1] = 35;
	p.dw[3] = 44;
	buf = write_read(fx, "dw2.exr", W, H, &p, 1, &len);
	g = lb_exr_decode_guide(buf, len, 0, NULL, NULL, NULL, &err);
	assert_non_null(g);
	assert_int_equal(g->nfg, 15 * 5);	/* x 0..14, y 35..39 */
	lb_guide_free(g);
	free(buf);
}

/* Two parts: the normals in the second, found by their layer. */
static void
test_multipart(void **state)
{
	fixture *fx = *state;
	static float zero[W * H];
	tx_chan beauty[] = {
		{ "A", 1, fx->s.a }, { "B", 1, zero }, { "G", 1, zero }, { "R", 1, zero },
	};
	tx_chan normals[] = {
		{ "N.X", 0, fx->s.nx }, { "N.Y", 0, fx->s.ny }, { "N.Z", 0, fx->s.nz },
	};
	tx_part p[2] = {
		{ "beauty", beauty, 4, { 0, 0, 0, 0 }, EXR_COMPRESSION_PIZ, 0, 0, 0, 0 },
		{ "normals", normals, 3, { 0, 0, 0, 0 }, EXR_COMPRESSION_ZIP, 1, 32, 8, 0 },
	};
	size_t len;
	unsigned char *buf = write_read(fx, "multi.exr", W, H, p, 2, &len);
	lb_exr_info info;
	lb_error err;
	lb_guide *g = lb_exr_decode_guide(buf, len, 0, NULL, NULL, &info, &err);

	if (g == NULL)
		fail_msg("%s", err.msg);
	assert_int_equal(info.parts, 2);
	assert_int_equal(info.part, 1);
	assert_string_equal(info.layer, "N");
	assert_string_equal(info.alpha, "");	/* A is in the other part */
	for (int i = 0; i < W * H; i++)
		assert_int_equal(g->alpha[i] > 0, fx->s.a[i] > 0);
	lb_guide_free(g);
	/* "R,G,B" when asked for by the part's name ... of the beauty */
	g = lb_exr_decode_guide(buf, len, 0, "beauty", NULL, &info, &err);
	assert_non_null(g);
	assert_int_equal(info.part, 0);
	lb_guide_free(g);
	assert_int_equal(lb_exr_verify(buf, len, 0, &info, &err), 0);
	free(buf);
}

/* The guide conventions on float data: world space through the camera, y
 * and z flipped, packed values. */
static void
test_conventions(void **state)
{
	fixture *fx = *state;
	float wx[W * H], wy[W * H], wz[W * H];
	tx_chan ch[] = {
		{ "ViewLayer.Combined.A", 0, fx->s.a },
		{ "ViewLayer.Normal.X", 0, wx },
		{ "ViewLayer.Normal.Y", 0, wy },
		{ "ViewLayer.Normal.Z", 0, wz },
	};
	tx_part p = { NULL, ch, 4, { 0, 0, 0, 0 }, EXR_COMPRESSION_ZIP, 0, 0, 0, 0 };
	/* a camera turned 90 degrees about world z, at (3, 4, 5), scaled 2x:
	 * camera x = world y, camera y = -world x, camera z = world z */
	double cam[16] = {
		0, -2, 0, 3,
		2, 0, 0, 4,
		0, 0, 2, 5,
		0, 0, 0, 1,
	};
	lb_spec spec;
	lb_guide_conv cv;
	lb_error err;
	size_t len;
	unsigned char *buf;
	lb_guide *g;

	for (int i = 0; i < W * H; i++) {
		/* world = R view: (x, y, z)_view -> (-y, x, z)_world */
		wx[i] = -fx->s.ny[i];
		wy[i] = fx->s.nx[i];
		wz[i] = fx->s.nz[i];
	}
	buf = write_read(fx, "world.exr", W, H, &p, 1, &len);
	lb_spec_init(&spec);
	spec.space = LB_SPACE_WORLD;
	spec.camera = calloc(1, sizeof *spec.camera);
	memcpy(spec.camera[0], cam, sizeof cam);
	spec.n_camera = 1;
	g = lb_map_decode_guide(buf, len, 0, &spec, 0, &err);
	if (g == NULL)
		fail_msg("%s", err.msg);
	assert_sphere(g, &fx->s, 1e-6);
	lb_guide_free(g);
	/* without the camera the same file is not the sphere */
	spec.space = LB_SPACE_VIEW;
	g = lb_map_decode_guide(buf, len, 0, &spec, 0, &err);
	assert_non_null(g);
	assert_true(fabs(g->n[(H / 2 * W + W - 8) * 3 + 0] - fx->s.nx[H / 2 * W + W - 8]) > 0.3);
	lb_guide_free(g);
	/* y down and z away negate those components */
	spec.flip_y = 1;
	spec.flip_z = 1;
	assert_int_equal(lb_guide_conv_for(&spec, 0, 1, &cv, &err), 0);
	assert_true(cv.signed_values && cv.flip_y && cv.flip_z && !cv.rotate);
	/* packed EXR values: 2v - 1 */
	spec.encoding = LB_ENCODING_PACKED;
	assert_int_equal(lb_guide_conv_for(&spec, 0, 1, &cv, &err), 0);
	assert_false(cv.signed_values);
	/* a camera matrix without rotation is refused naming the key */
	spec.space = LB_SPACE_WORLD;
	memset(spec.camera[0], 0, sizeof spec.camera[0]);
	assert_int_equal(lb_guide_conv_for(&spec, 0, 1, &cv, &err), -1);
	assert_string_equal(err.field, "guide.camera");
	lb_spec_free(&spec);
	free(buf);
}

/* Perspective: each pixel's normal in the view basis of its ray, so a
 * surface facing the eye gets the lit sphere's centre anywhere in the
 * frame, and the centre pixel's basis is the screen's. */
static void
test_perspective(void **state)
{
	lb_guide_conv cv = { .signed_values = 1, .perspective = 1 };
	lb_guide *g = lb_guide_new(101, 51, NULL);
	float row[101 * 3];
	double t = tan(60 * M_PI / 360);	/* fov 60 degrees */

	(void)state;
	cv.tan_half_fov = t;
	for (int x = 0; x < 101; x++) {
		/* the direction from pixel (x, 25) to the eye */
		double sx = ((x + 0.5) / 101 * 2 - 1) * t;
		double sy = (1 - (25 + 0.5) / 51 * 2) * t * 51 / 101;
		double l = sqrt(sx * sx + sy * sy + 1);

		row[x * 3 + 0] = (float)(-sx / l);
		row[x * 3 + 1] = (float)(-sy / l);
		row[x * 3 + 2] = (float)(1 / l);
	}
	lb_guide_put_row(g, 25, row, 3, &cv);
	for (int x = 0; x < 101; x += 10) {
		tu_assert_near(g->n[(25 * 101 + x) * 3 + 0], 0, 1e-6);
		tu_assert_near(g->n[(25 * 101 + x) * 3 + 1], 0, 1e-6);
		tu_assert_near(g->n[(25 * 101 + x) * 3 + 2], 1, 1e-6);
	}
	/* at the edges, a normal facing the screen's z leans away from the
	 * ray, outwards */
	for (int x = 0; x < 101; x++) {
		row[x * 3 + 0] = 0;
		row[x * 3 + 1] = 0;
		row[x * 3 + 2] = 1;
	}
	lb_guide_put_row(g, 25, row, 3, &cv);
	tu_assert_near(g->n[(25 * 101 + 50) * 3 + 2], 1, 1e-6);	/* the centre */
	assert_true(g->n[(25 * 101 + 100) * 3 + 0] > 0.4);	/* right edge */
	assert_true(g->n[(25 * 101 + 0) * 3 + 0] < -0.4);	/* left edge */
	lb_guide_free(g);
}

/* Limits from the header, before any pixel: size, channels, bombs; and
 * damaged data is an error, not a crash. */
static void
test_limits_and_damage(void **state)
{
	fixture *fx = *state;
	size_t len;
	unsigned char *buf = blender_file(fx, EXR_COMPRESSION_ZIP, 1, 0, &len);
	lb_exr_info info;
	lb_error err;

	/* over max_pixels */
	assert_int_equal(lb_exr_probe(buf, len, W * H - 1, NULL, &info, &err), -1);
	assert_int_equal(err.code, LB_ELIMIT);
	assert_non_null(strstr(err.msg, "over the limit"));
	assert_int_equal(lb_exr_probe(buf, len, W * H, NULL, &info, &err), 0);
	/* a header that claims far more pixels than its bytes can hold: a
	 * 2048^2 image cut after 4 KB (32 MB of pixels) */
	{
		static float zero[2048 * 16];
		tx_chan ch[] = {
			{ "A", 1, zero }, { "B", 1, zero }, { "G", 1, zero }, { "R", 1, zero },
		};
		tx_part p = { NULL, ch, 4, { 0, 0, 0, 0 }, EXR_COMPRESSION_ZIP, 0, 0, 0, 1 };
		size_t blen;
		unsigned char *big = write_read(fx, "big.exr", 2048, 2048, &p, 1, &blen);

		assert_int_equal(lb_exr_probe(big, blen, 0, NULL, &info, &err), 0);
		assert_int_equal(lb_exr_probe(big, 4096, 0, NULL, &info, &err), -1);
		assert_int_equal(err.code, LB_ELIMIT);
		assert_non_null(strstr(err.msg, "decompression bomb"));
		free(big);
	}
	/* a flipped byte in the pixel data: decode and verify refuse it */
	{
		unsigned char *bad = malloc(len);

		memcpy(bad, buf, len);
		for (size_t i = len - 200; i < len - 100; i++)
			bad[i] ^= 0x5a;
		assert_null(lb_exr_decode_guide(bad, len, 0, NULL, NULL, NULL, &err));
		assert_int_equal(err.code, LB_EFORMAT);
		assert_int_equal(lb_exr_verify(bad, len, 0, NULL, &err), -1);
		assert_true(err.msg[0] != '\0');
		free(bad);
	}
	/* not EXR at all */
	assert_int_equal(lb_exr_probe("\x89PNG\r\n\x1a\n", 8, 0, NULL, &info, &err), -1);
	assert_non_null(strstr(err.msg, "not an OpenEXR file"));
	assert_int_equal(lb_map_verify("GIF89a..", 8, 0, NULL, &err), -1);
	assert_non_null(strstr(err.msg, "not a PNG or OpenEXR file"));
	free(buf);
}

/* Every channel found by its name, whatever its place in the file (the
 * library sorts them: A, B, G, R), its type and the file's layout: plain
 * RGBA in half, the layout most writers use and whose alpha once came out
 * as R (OpenEXRCore 3.1.5's unpacker for four half channels written in
 * the reverse of their file order), float, mixed, RGB, named layers, an
 * extra integer channel; scanline and tiled; uncompressed (which the
 * library may read straight into the caller's buffers) and compressed. */
static void
test_channel_order(void **state)
{
	fixture *fx = *state;
	static float alpha[W * H], id[W * H];
	enum { HALF = 1, FLOAT = 0, UINT = TX_UINT };
	static const struct {
		const char *what;
		const char *names[5];	/* x, y, z, alpha (or NULL), extra */
		int types[5];
		const char *layer;	/* what lb_exr_info.layer says */
		int use_alpha;		/* the alpha channel is read */
	} cases[] = {
		{ "RGBA half", { "R", "G", "B", "A", NULL },
		  { HALF, HALF, HALF, HALF }, "", 1 },
		{ "RGBA float", { "R", "G", "B", "A", NULL },
		  { FLOAT, FLOAT, FLOAT, FLOAT }, "", 1 },
		{ "RGB half, A float", { "R", "G", "B", "A", NULL },
		  { HALF, HALF, HALF, FLOAT }, "", 1 },
		{ "RGB float, A half", { "R", "G", "B", "A", NULL },
		  { FLOAT, FLOAT, FLOAT, HALF }, "", 1 },
		{ "RGB half", { "R", "G", "B", NULL, NULL },
		  { HALF, HALF, HALF }, "", 0 },
		{ "RGB float", { "R", "G", "B", NULL, NULL },
		  { FLOAT, FLOAT, FLOAT }, "", 0 },
		{ "N.XYZ + A half", { "N.X", "N.Y", "N.Z", "A", NULL },
		  { HALF, HALF, HALF, HALF }, "N", 1 },
		{ "N.XYZ + N.A half", { "N.X", "N.Y", "N.Z", "N.A", NULL },
		  { HALF, HALF, HALF, HALF }, "N", 1 },
		{ "RGBA half + uint id", { "R", "G", "B", "A", "id" },
		  { HALF, HALF, HALF, HALF, UINT }, "", 1 },
		{ "RGBA float + uint id", { "R", "G", "B", "A", "id" },
		  { FLOAT, FLOAT, FLOAT, FLOAT, UINT }, "", 1 },
		/* an integer alpha is no coverage: the normals alone */
		{ "RGB half, A uint", { "R", "G", "B", "A", NULL },
		  { HALF, HALF, HALF, UINT }, "", 0 },
		/* a fourth channel not read, of each type */
		{ "N.XYZ half + Z half", { "N.X", "N.Y", "N.Z", NULL, "Z" },
		  { HALF, HALF, HALF, 0, HALF }, "N", 0 },
		{ "N.XYZ half + Z float", { "N.X", "N.Y", "N.Z", NULL, "Z" },
		  { HALF, HALF, HALF, 0, FLOAT }, "N", 0 },
		{ "N.XYZ float + Z half", { "N.X", "N.Y", "N.Z", NULL, "Z" },
		  { FLOAT, FLOAT, FLOAT, 0, HALF }, "N", 0 },
		{ "N.XYZ float + Z float", { "N.X", "N.Y", "N.Z", NULL, "Z" },
		  { FLOAT, FLOAT, FLOAT, 0, FLOAT }, "N", 0 },
	};
	static const struct {
		exr_compression_t c;
		int tiled;
	} layouts[] = {
		{ EXR_COMPRESSION_NONE, 0 }, { EXR_COMPRESSION_ZIP, 0 },
		{ EXR_COMPRESSION_PIZ, 0 }, { EXR_COMPRESSION_RLE, 0 },
		{ EXR_COMPRESSION_NONE, 1 }, { EXR_COMPRESSION_ZIPS, 1 },
		{ EXR_COMPRESSION_PIZ, 1 },
	};

	/* an alpha unlike the normals' values, and an ID pass */
	for (int i = 0; i < W * H; i++) {
		alpha[i] = fx->s.a[i] * (i % 2 ? 0.75f : 0.5f);
		id[i] = (float)(i % 7);
	}
	for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++)
		for (size_t l = 0; l < sizeof layouts / sizeof layouts[0]; l++) {
			const float *data[5] = { fx->s.nx, fx->s.ny, fx->s.nz, alpha, id };
			tx_chan ch[5];
			tx_part p = { NULL, ch, 0, { 0, 0, 0, 0 }, layouts[l].c,
				      layouts[l].tiled, 16, 8, 0 };
			size_t len;
			unsigned char *buf;
			lb_exr_info info;
			lb_error err;
			lb_image *img;
			lb_guide *g;

			for (int c = 0; c < 5; c++)
				if (cases[k].names[c] != NULL)
					ch[p.nch++] = (tx_chan){ cases[k].names[c],
								 cases[k].types[c], data[c] };
			buf = write_read(fx, "order.exr", W, H, &p, 1, &len);
			assert_non_null(buf);
			img = lb_exr_decode(buf, len, 0, NULL, &info, &err);
			if (img == NULL)
				fail_msg("%s (layout %zu): %s", cases[k].what, l, err.msg);
			assert_string_equal(info.layer, cases[k].layer);
			assert_string_equal(info.chan[0], cases[k].names[0]);
			assert_string_equal(info.chan[2], cases[k].names[2]);
			assert_string_equal(info.alpha,
					    cases[k].use_alpha ? cases[k].names[3] : "");
			assert_int_equal(img->c, cases[k].use_alpha ? 4 : 3);
			for (int i = 0; i < W * H; i++)
				for (int c = 0; c < img->c; c++) {
					double e = cases[k].types[c] == HALF ? 1e-3 : 1e-7;
					double got = img->px[(size_t)i * img->c + c];

					if (fabs(got - data[c][i]) > e)
						fail_msg("%s (layout %zu): pixel %d, %s is %g, not %g",
							 cases[k].what, l, i,
							 cases[k].names[c], got, data[c][i]);
				}
			lb_image_free(img);
			/* and as a guide: the sphere, its alpha where it has one */
			g = lb_exr_decode_guide(buf, len, 0, NULL, NULL, NULL, &err);
			if (g == NULL)
				fail_msg("%s: %s", cases[k].what, err.msg);
			for (int i = 0; i < W * H; i++) {
				double a = cases[k].use_alpha ? alpha[i] : fx->s.a[i];

				tu_assert_near(g->alpha[i], a, 1e-3);
				if (a > 0)
					tu_assert_near(g->n[i * 3], fx->s.nx[i], 2e-3);
			}
			lb_guide_free(g);
			/* the upload check of every layout (an uncompressed one
			 * the library may read straight into the caller's
			 * pointers, which a check must not let it do) */
			if (lb_exr_verify(buf, len, 0, NULL, &err) != 0)
				fail_msg("verify %s (layout %zu): %s", cases[k].what, l,
					 err.msg);
			free(buf);
		}
}

/* The smallest images: one pixel, one column, one row, in half RGBA,
 * where planes of one pixel lie side by side. (Not a tiled row of one
 * line: OpenEXRCore 3.1.5 writes those wrong, OpenImageIO reads garbage
 * back too; tests/cli/test_exr_foreign.sh reads OpenImageIO's.) */
static void
test_tiny(void **state)
{
	fixture *fx = *state;
	static const int sizes[][3] = {
		{ 1, 1, 0 }, { 1, 5, 0 }, { 7, 1, 0 }, { 1, 1, 1 }, { 1, 5, 1 },
		{ 5, 2, 1 },
	};
	float v[4][10];

	for (int c = 0; c < 4; c++)
		for (int i = 0; i < 10; i++)
			v[c][i] = 0.125f * (float)(c + 1) + 0.0625f * (float)i;
	for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
		int w = sizes[s][0], h = sizes[s][1], tiled = sizes[s][2];

		{
			tx_chan ch[] = {
				{ "R", 1, v[0] }, { "G", 1, v[1] }, { "B", 1, v[2] },
				{ "A", 1, v[3] },
			};
			tx_part p = { NULL, ch, 4, { 0, 0, 0, 0 }, EXR_COMPRESSION_ZIP,
				      tiled, 4, 4, 0 };
			size_t len;
			unsigned char *buf = write_read(fx, "tiny.exr", w, h, &p, 1, &len);
			lb_error err;
			lb_image *img = lb_exr_decode(buf, len, 0, NULL, NULL, &err);

			if (img == NULL)
				fail_msg("%dx%d: %s", w, h, err.msg);
			for (int i = 0; i < w * h; i++)
				for (int c = 0; c < 4; c++)
					if (img->px[i * 4 + c] != v[c][i])
						fail_msg("%dx%d %s: pixel %d channel %d is %g, not %g",
							 w, h, tiled ? "tiled" : "scanline", i,
							 c, img->px[i * 4 + c], v[c][i]);
			lb_image_free(img);
			free(buf);
		}
	}
}

/* A tiled MIP map: level 0 is the image, whatever the levels above it
 * hold (here the normals turned around and no coverage). RIP maps are read
 * the same way (level 0, 0), but nothing here writes one: OpenEXRCore
 * 3.1.5 numbers their chunks wrong, OpenImageIO writes none. */
static void
test_levels(void **state)
{
	fixture *fx = *state;
	static float nx[W * H], ny[W * H], nz[W * H], na[W * H];
	const float *upper[4] = { na, nz, ny, nx };

	for (int i = 0; i < W * H; i++) {
		nx[i] = -fx->s.nx[i];
		ny[i] = -fx->s.ny[i];
		nz[i] = -fx->s.nz[i];
		na[i] = 0;
	}
	for (int half = 0; half < 2; half++) {
		tx_chan ch[] = {
			{ "A", half, fx->s.a }, { "B", half, fx->s.nz },
			{ "G", half, fx->s.ny }, { "R", half, fx->s.nx },
		};
		tx_part p = { NULL, ch, 4, { 0, 0, 0, 0 }, EXR_COMPRESSION_ZIP, 1, 16, 16,
			      0 };
		char path[128];
		unsigned char *buf;
		size_t len;
		lb_exr_info info;
		lb_error err;
		lb_guide *g;

		snprintf(path, sizeof path, "%s/levels.exr", fx->dir);
		assert_int_equal(tx_write_levels(path, W, H, &p, 1,
						 EXR_TILE_MIPMAP_LEVELS, upper), 0);
		assert_int_equal(lb_file_read(path, 1 << 28, &buf, &len, &err), 0);
		g = lb_exr_decode_guide(buf, len, 0, NULL, NULL, &info, &err);
		if (g == NULL)
			fail_msg("mipmap %s: %s", half ? "half" : "float", err.msg);
		assert_int_equal(info.tiled, 1);
		assert_sphere(g, &fx->s, half ? 2e-3 : 1e-6);
		if (lb_exr_verify(buf, len, 0, NULL, &err) != 0)
			fail_msg("verify mipmap %s: %s", half ? "half" : "float",
				 err.msg);
		lb_guide_free(g);
		free(buf);
	}
}

/* n channels named c0000.. (R, G, B first when rgb), half or float, no
 * data: for files whose chunks are given packed. */
static tx_chan *
many_channels(int n, int half, int rgb)
{
	static char names[1100][16];	/* "c%04d" of any int fits */
	static tx_chan ch[1100];

	assert_true(n <= 1100);
	for (int i = 0; i < n; i++) {
		if (rgb && i < 3)
			snprintf(names[i], sizeof names[i], "%c", "RGB"[i]);
		else
			snprintf(names[i], sizeof names[i], "c%04d", i);
		ch[i] = (tx_chan){ names[i], half, NULL };
	}
	return ch;
}

/* Write parts whose chunks are `packed` to DIR/name, read it back. */
static unsigned char *
write_packed(fixture *fx, const char *name, int w, int h, const tx_part *p,
	     int np, const tx_packed *packed, int npacked, size_t *len)
{
	char path[128];
	unsigned char *buf = NULL;
	lb_error err;

	snprintf(path, sizeof path, "%s/%s", fx->dir, name);
	assert_int_equal(tx_write_packed(path, w, h, p, np, packed, npacked), 0);
	assert_int_equal(lb_file_read(path, 1 << 28, &buf, len, &err), 0);
	return buf;
}

/* What a probe (and a verify) of buf says: 0, or -1 with err. */
static void
assert_refused(const unsigned char *buf, size_t len, uint64_t max_pixels,
	       lb_errcode code, const char *field, const char *msg)
{
	lb_exr_info info;
	lb_error err;

	lb_error_clear(&err);
	if (lb_exr_probe(buf, len, max_pixels, NULL, &info, &err) == 0)
		fail_msg("probe accepted what should be refused: %s", msg);
	if (err.code != code || strcmp(err.field, field) != 0 ||
	    strstr(err.msg, msg) == NULL)
		fail_msg("probe: [%s] %s (%s), not [%s] %s", err.field, err.msg,
			 lb_errcode_name(err.code), field, msg);
	lb_error_clear(&err);
	if (lb_exr_verify(buf, len, max_pixels, NULL, &err) == 0)
		fail_msg("verify accepted what should be refused: %s", msg);
	if (err.code != code || strcmp(err.field, field) != 0 ||
	    strstr(err.msg, msg) == NULL)
		fail_msg("verify: [%s] %s (%s), not [%s] %s", err.field, err.msg,
			 lb_errcode_name(err.code), field, msg);
}

/* Issue 23, finding 1: a chunk's decoded size is capped from the header,
 * whatever the file's size: the 1 MB file whose one 2048^2 tile of 64
 * float channels decodes to 1 GiB (which the whole-file ratio let
 * through), a PIZ block of 32 scanlines 16384 wide, tiles over 4096 a
 * side; 64 MiB itself is fine. */
static void
test_chunk_caps(void **state)
{
	fixture *fx = *state;
	size_t junk_len = (size_t)1 << 20, len;
	unsigned char *junk = calloc(junk_len, 1), *buf;
	tx_packed pk = { junk, junk_len };
	lb_exr_info info;
	lb_error err;

	assert_non_null(junk);
	{
		tx_part p = { NULL, many_channels(64, 0, 1), 64, { 0, 0, 0, 0 },
			      EXR_COMPRESSION_ZIP, 1, 2048, 2048, 0 };

		buf = write_packed(fx, "tile-bomb.exr", 2048, 2048, &p, 1, &pk, 1, &len);
		assert_true(len > junk_len && len < junk_len + 4096);
		assert_refused(buf, len, 0, LB_ELIMIT, "exr.chunk",
			       "part 0: a tile of 2048x2048 pixels and 64 channels decodes to 1073741824 bytes, more than the 64 MiB a chunk may");
		assert_null(lb_exr_decode_guide(buf, len, 0, NULL, NULL, NULL, &err));
		assert_string_equal(err.field, "exr.chunk");
		free(buf);
	}
	{
		/* 8 half channels: 64 MiB, the cap; 9: over it */
		tx_part p = { NULL, many_channels(8, 1, 1), 8, { 0, 0, 0, 0 },
			      EXR_COMPRESSION_ZIP, 1, 2048, 2048, 0 };

		buf = write_packed(fx, "tile-cap.exr", 2048, 2048, &p, 1, &pk, 1, &len);
		if (lb_exr_probe(buf, len, 0, NULL, &info, &err) != 0)
			fail_msg("a 64 MiB tile: %s", err.msg);
		free(buf);
		p.ch = many_channels(9, 1, 1);
		p.nch = 9;
		buf = write_packed(fx, "tile-cap.exr", 2048, 2048, &p, 1, &pk, 1, &len);
		assert_refused(buf, len, 0, LB_ELIMIT, "exr.chunk",
			       "decodes to 75497472 bytes, more than the 64 MiB");
		free(buf);
	}
	{
		tx_part p = { NULL, many_channels(64, 0, 1), 64, { 0, 0, 0, 0 },
			      EXR_COMPRESSION_PIZ, 0, 0, 0, 0 };

		buf = write_packed(fx, "lines-bomb.exr", 16384, 32, &p, 1, &pk, 1, &len);
		assert_refused(buf, len, 0, LB_ELIMIT, "exr.chunk",
			       "part 0: a scanline chunk of 16384x32 pixels and 64 channels decodes to 134217728 bytes");
		free(buf);
	}
	{
		/* a tile of 8192^2 over a 64x64 image: small, but no writer's */
		tx_part p = { NULL, many_channels(3, 1, 1), 3, { 0, 0, 0, 0 },
			      EXR_COMPRESSION_NONE, 1, 8192, 8192, 0 };
		tx_packed raw = { junk, 64 * 64 * 3 * 2 };

		buf = write_packed(fx, "big-tile.exr", 64, 64, &p, 1, &raw, 1, &len);
		assert_refused(buf, len, 0, LB_ELIMIT, "exr.chunk",
			       "part 0 has tiles of 8192x8192 pixels; at most 4096 a side are read");
		free(buf);
	}
	free(junk);
}

/* Per chunk, before it is decoded: a chunk whose packed bytes are too few
 * for what it decodes to (more than 1400:1, which no codec reaches) is a
 * bomb, though the file as a whole is not. */
static void
test_chunk_ratio(void **state)
{
	fixture *fx = *state;
	static unsigned char stored[64 * 16 * 12];
	tx_packed pk[4] = {
		{ stored, sizeof stored }, { stored, sizeof stored },
		{ stored, sizeof stored }, { "\x78\x9c\x03\x00", 4 },
	};
	tx_part p = { NULL, many_channels(3, 0, 1), 3, { 0, 0, 0, 0 },
		      EXR_COMPRESSION_ZIP, 0, 0, 0, 0 };
	size_t len;
	unsigned char *buf;
	lb_error err;

	/* ZIP: 16 lines a chunk; 3 chunks stored as they are, the 4th 4 bytes */
	buf = write_packed(fx, "chunk-ratio.exr", 64, 64, &p, 1, pk, 4, &len);
	lb_error_clear(&err);
	assert_int_equal(lb_exr_verify(buf, len, 0, NULL, &err), -1);
	assert_int_equal(err.code, LB_ELIMIT);
	assert_string_equal(err.field, "exr.chunk");
	assert_string_equal(err.msg, "decompression bomb: part 0, chunk 3 decodes to 12288 bytes from 4 (more than 1400:1)");
	assert_null(lb_exr_decode_guide(buf, len, 0, NULL, NULL, NULL, &err));
	assert_string_equal(err.field, "exr.chunk");
	free(buf);
	/* the same 4 chunks stored: fine */
	pk[3] = pk[0];
	buf = write_packed(fx, "chunk-ratio.exr", 64, 64, &p, 1, pk, 4, &len);
	if (lb_exr_verify(buf, len, 0, NULL, &err) != 0)
		fail_msg("stored chunks: %s", err.msg);
	free(buf);
}

/* The parts together: data-window pixels x channels of every part at most
 * max_pixels x 64, however each part alone fares; and 1025 channels are a
 * limit of their own (exr.channels), not a size. */
static void
test_part_limits(void **state)
{
	fixture *fx = *state;
	static float zero[64 * 64];
	static tx_chan a[80];
	static char names[80][8];
	tx_part parts[2] = {
		{ "a", a, 40, { 0, 0, 0, 0 }, EXR_COMPRESSION_ZIP, 0, 0, 0, 0 },
		{ "b", a, 40, { 0, 0, 0, 0 }, EXR_COMPRESSION_ZIP, 0, 0, 0, 0 },
	};
	size_t len;
	unsigned char *buf;
	lb_exr_info info;
	lb_error err;

	for (int i = 0; i < 80; i++) {
		if (i < 3)
			snprintf(names[i], sizeof names[i], "%c", "RGB"[i]);
		else
			snprintf(names[i], sizeof names[i], "c%02d", i);
		a[i] = (tx_chan){ names[i], 1, zero };
	}
	buf = write_read(fx, "parts.exr", 64, 64, parts, 2, &len);
	assert_refused(buf, len, 64 * 64, LB_ELIMIT, "exr.samples",
		       "the file's 2 parts hold 327680 samples (pixels x channels), more than max_pixels (4096) x 64");
	/* each part alone is within the limit; with a larger max_pixels, so
	 * are both */
	if (lb_exr_verify(buf, len, 2 * 64 * 64, &info, &err) != 0)
		fail_msg("2 parts of 40 channels, max_pixels 8192: %s", err.msg);
	free(buf);
	/* one part: 64 channels a pixel pass, 65 don't */
	parts[0].nch = 64;
	buf = write_read(fx, "parts.exr", 64, 64, parts, 1, &len);
	if (lb_exr_verify(buf, len, 64 * 64, &info, &err) != 0)
		fail_msg("64 channels: %s", err.msg);
	free(buf);
	parts[0].nch = 65;
	buf = write_read(fx, "parts.exr", 64, 64, parts, 1, &len);
	assert_refused(buf, len, 64 * 64, LB_ELIMIT, "exr.samples",
		       "hold 266240 samples");
	free(buf);
	/* 1025 channels */
	{
		tx_chan *ch = many_channels(1025, 1, 1);
		static float z16[16];
		tx_part p = { NULL, ch, 1025, { 0, 0, 0, 0 }, EXR_COMPRESSION_ZIP, 0,
			      0, 0, 0 };

		for (int i = 0; i < 1025; i++)
			ch[i].data = z16;
		buf = write_read(fx, "channels.exr", 4, 4, &p, 1, &len);
		assert_refused(buf, len, 0, LB_ELIMIT, "exr.channels",
			       "part 0 has 1025 channels, more than the 1024 a part may have");
		free(buf);
	}
}

/* Issue 23, finding 10: what a store would keep beside the image. Bytes
 * after the last chunk or between two, past 64, are refused at the
 * upload check; a 2 MiB string attribute is refused by name. */
static void
test_layout(void **state)
{
	fixture *fx = *state;
	size_t len, n;
	unsigned char *buf = blender_file(fx, EXR_COMPRESSION_ZIP, 1, 0, &len);
	unsigned char *big = calloc(len + 5000, 1);
	uint64_t first = 0;
	size_t table = 0;
	lb_error err;

	assert_non_null(big);
	/* 64 bytes after: slack; 5000: refused */
	memcpy(big, buf, len);
	memset(big + len, 'x', 5000);
	if (lb_exr_verify(big, len + 64, 0, NULL, &err) != 0)
		fail_msg("64 bytes after the last chunk: %s", err.msg);
	assert_int_equal(lb_exr_verify(big, len + 5000, 0, NULL, &err), -1);
	assert_int_equal(err.code, LB_EFORMAT);
	assert_string_equal(err.field, "exr.trailing");
	assert_non_null(strstr(err.msg, "5000 bytes follow the last chunk"));
	/* 5000 bytes before the last of the 3 chunks (40 lines, 16 a chunk),
	 * its offset moved past them: the table is where its first entry
	 * points just past it */
	for (n = 8; n + 24 <= len; n++) {
		memcpy(&first, buf + n, 8);	/* little-endian, as the host */
		if (first == n + 24)
			break;
	}
	assert_true(n + 24 <= len);
	table = n;
	{
		uint64_t last;
		size_t at;

		memcpy(&last, buf + table + 16, 8);
		at = (size_t)last;
		memcpy(big, buf, at);
		memset(big + at, 'y', 5000);
		memcpy(big + at + 5000, buf + at, len - at);
		last += 5000;
		memcpy(big + table + 16, &last, 8);
		assert_int_equal(lb_exr_verify(big, len + 5000, 0, NULL, &err), -1);
		assert_string_equal(err.field, "exr.trailing");
		assert_string_equal(err.msg, "5000 bytes between the chunks belong to none of them");
		/* what a decode needs is all there */
		{
			lb_guide *g = lb_exr_decode_guide(big, len + 5000, 0, NULL, NULL,
							  NULL, &err);

			if (g == NULL)
				fail_msg("decode with a gap: %s", err.msg);
			lb_guide_free(g);
		}
	}
	free(big);
	free(buf);
	/* a 2 MiB "comments" attribute; 1 KB is fine */
	{
		static float zero[W * H];
		size_t clen = (size_t)2 << 20;
		char *c = malloc(clen + 1);
		tx_chan ch[] = { { "B", 1, zero }, { "G", 1, zero }, { "R", 1, zero } };
		tx_part p = { NULL, ch, 3, { 0, 0, 0, 0 }, EXR_COMPRESSION_ZIP, 0, 0, 0, 0 };
		char path[128];

		assert_non_null(c);
		memset(c, 'c', clen);
		c[1024] = '\0';
		snprintf(path, sizeof path, "%s/comments.exr", fx->dir);
		assert_int_equal(tx_write_comments(path, W, H, &p, 1, c), 0);
		assert_int_equal(lb_file_read(path, 1 << 28, &buf, &len, &err), 0);
		if (lb_exr_verify(buf, len, 0, NULL, &err) != 0)
			fail_msg("1 KB of comments: %s", err.msg);
		free(buf);
		c[1024] = 'c';
		c[clen] = '\0';
		assert_int_equal(tx_write_comments(path, W, H, &p, 1, c), 0);
		assert_int_equal(lb_file_read(path, 1 << 28, &buf, &len, &err), 0);
		assert_refused(buf, len, 0, LB_EFORMAT, "exr.header",
			       "more than the 1048576 allowed; the largest is \"comments\" (string) of part 0, 2097172 bytes");
		free(buf);
		free(c);
	}
}

/* The upload check under a deadline or a stop flag: refused with
 * LB_ECANCELED before its first chunk once either is past; never without
 * one. */
static void
test_verify_until(void **state)
{
	fixture *fx = *state;
	size_t len;
	unsigned char *buf = blender_file(fx, EXR_COMPRESSION_ZIP, 1, 0, &len);
	atomic_int flag = 0;
	lb_cancel stop = { &flag, 0 };
	lb_error err;

	assert_int_equal(lb_exr_verify_until(buf, len, 0, NULL, NULL, &err), 0);
	assert_int_equal(lb_exr_verify_until(buf, len, 0, &stop, NULL, &err), 0);
	atomic_store(&flag, 1);
	assert_int_equal(lb_exr_verify_until(buf, len, 0, &stop, NULL, &err), -1);
	assert_int_equal(err.code, LB_ECANCELED);
	atomic_store(&flag, 0);
	stop.deadline = lb_clock_mono() - 1;
	assert_int_equal(lb_exr_verify_until(buf, len, 0, &stop, NULL, &err), -1);
	assert_int_equal(err.code, LB_ECANCELED);
	assert_true(lb_cancel_timed_out(&stop));
	stop.deadline = lb_clock_mono() + 3600;
	assert_int_equal(lb_exr_verify_until(buf, len, 0, &stop, NULL, &err), 0);
	free(buf);
}

/* Normals in integer channels make no sense: refused, naming the channel.
 * An integer channel the normals don't need is no reason to refuse. */
static void
test_uint_normals(void **state)
{
	fixture *fx = *state;
	tx_chan ch[] = {
		{ "A", 1, fx->s.a }, { "B", 1, fx->s.nz }, { "G", 1, fx->s.ny },
		{ "R", TX_UINT, fx->s.a },
	};
	tx_part p = { NULL, ch, 4, { 0, 0, 0, 0 }, EXR_COMPRESSION_ZIP, 0, 0, 0, 0 };
	size_t len;
	unsigned char *buf = write_read(fx, "uint.exr", W, H, &p, 1, &len);
	lb_exr_info info;
	lb_error err;

	assert_null(lb_exr_decode_guide(buf, len, 0, NULL, NULL, &info, &err));
	assert_int_equal(err.code, LB_EFORMAT);
	assert_string_equal(err.msg, "channel R holds 32-bit integers; normals need "
			    "half or float channels");
	/* the upload check reads every channel, integers included */
	assert_int_equal(lb_exr_verify(buf, len, 0, NULL, &err), 0);
	free(buf);
}

/* A position pass: its three channels as floats, as stored. */
static void
test_position(void **state)
{
	fixture *fx = *state;
	float px[W * H], py[W * H], pz[W * H];
	tx_chan ch[] = {
		{ "ViewLayer.Combined.A", 1, fx->s.a },
		{ "ViewLayer.Position.X", 0, px },
		{ "ViewLayer.Position.Y", 0, py },
		{ "ViewLayer.Position.Z", 0, pz },
	};
	tx_part p = { NULL, ch, 4, { 0, 0, 0, 0 }, EXR_COMPRESSION_ZIP, 0, 0, 0, 0 };
	char path[128];
	lb_error err;
	lb_image *img;

	for (int i = 0; i < W * H; i++) {
		px[i] = (float)(i % W) * 0.25f - 3;
		py[i] = (float)(i / W) * -0.5f;
		pz[i] = 100.0f + i;
	}
	snprintf(path, sizeof path, "%s/pos.exr", fx->dir);
	assert_int_equal(tx_write(path, W, H, &p, 1), 0);
	img = lb_map_read_position(path, 0, &err);
	if (img == NULL)
		fail_msg("%s", err.msg);
	assert_int_equal(img->c, 4);
	for (int i = 0; i < W * H; i++) {
		assert_true(img->px[i * 4 + 0] == px[i]);
		assert_true(img->px[i * 4 + 2] == pz[i]);
		assert_true(img->px[i * 4 + 3] == fx->s.a[i]);
	}
	lb_image_free(img);
}


/* ---- the decoder's own steps, against references ---- */

/* Imath's half to float, as OpenEXRCore 3.1.5 converts without F16C. */
static uint32_t
imath_half_bits(uint16_t h)
{
	uint32_t hexpmant = (uint32_t)h << 17 >> 4, v = (uint32_t)(h >> 15) << 31;

	if (hexpmant >= 0x00800000) {
		v |= hexpmant;
		if (hexpmant < 0x0f800000)
			v += 0x38000000;
		else
			v |= 0x7f800000;
	} else if (hexpmant != 0) {
		uint32_t lc = (uint32_t)__builtin_clz(hexpmant) - 8;

		v |= 0x38800000;
		v |= hexpmant << lc;
		v -= lc << 23;
	}
	return v;
}

/* Every half as Imath converts it (NaN payloads too); ZIP's predictor
 * undone as the library's scalar loop does it. */
static void
test_decode_steps(void **state)
{
	static uint8_t a[70000], b[70000];
	uint32_t seed = 12345;

	(void)state;
	for (uint32_t h = 0; h < 65536; h++) {
		float f = lb_exr_half_to_float((uint16_t)h);
		uint32_t bits;

		memcpy(&bits, &f, sizeof bits);
		if (bits != imath_half_bits((uint16_t)h))
			fail_msg("half %04x: %08x, Imath %08x", h, bits,
				 imath_half_bits((uint16_t)h));
	}
	for (int t = 0; t < 400; t++) {
		size_t n = t < 100 ? (size_t)t : (size_t)(seed % sizeof a);

		for (size_t i = 0; i < n; i++) {
			seed = seed * 1103515245u + 12345u;
			a[i] = b[i] = t % 4 == 1 ? 255 : t % 4 == 2 ? (i % 9 ? 0 : seed >> 24)
							       : (uint8_t)(seed >> 16);
		}
		for (size_t i = 1; i < n; i++)
			b[i] = (uint8_t)(b[i - 1] + b[i] - 128);
		lb_exr_zip_reconstruct(a, n);
		assert_memory_equal(a, b, n ? n : 1);
	}
}

/* The guide as the reader made it before it unpacked chunks itself: the
 * library's read, decompression and unpacking of every channel of the
 * part into planes of floats (its generic unpacker, or its planar one of
 * half to float: both right), the wanted planes interleaved into rows,
 * lb_guide_put_row on each. A single-part file whose data window is its
 * display window. */
static lb_guide *
reference_guide(const unsigned char *buf, size_t len, const char *layer,
		const lb_guide_conv *cv)
{
	exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
	exr_decode_pipeline_t dec = EXR_DECODE_PIPELINE_INITIALIZER;
	exr_context_t ctx = NULL;
	lb_exr_info info;
	lb_error err;
	lb_guide *g;
	char path[] = "/tmp/lbexr-ref.XXXXXX";
	int fd = mkstemp(path), first = 1, c, want[4] = { -1, -1, -1, -1 };
	const exr_attr_chlist_t *cl = NULL;
	exr_storage_t st;
	uint32_t tw = 0, th = 0;
	float *planes, *row;
	exr_result_t (*decompress)(exr_decode_pipeline_t *) = NULL;

	assert_true(fd >= 0);
	assert_int_equal(write(fd, buf, len), (ssize_t)len);
	close(fd);
	assert_int_equal(lb_exr_probe(buf, len, 0, layer, &info, &err), 0);
	assert_int_equal(exr_start_read(&ctx, path, &init), EXR_ERR_SUCCESS);
	unlink(path);
	exr_get_channels(ctx, 0, &cl);
	exr_get_storage(ctx, 0, &st);
	c = info.alpha[0] ? 4 : 3;
	for (int i = 0; i < cl->num_channels; i++)
		for (int k = 0; k < c; k++)
			if (strcmp(cl->entries[i].name.str, k < 3 ? info.chan[k]
								    : info.alpha) == 0)
				want[k] = i;
	g = lb_guide_new(info.w, info.h, &err);
	assert_non_null(g);
	g->has_alpha = c == 4;
	planes = calloc((size_t)cl->num_channels * info.w * info.h, sizeof(float));
	row = malloc((size_t)info.w * c * sizeof(float));
	assert_non_null(planes);
	if (st == EXR_STORAGE_TILED) {
		exr_tile_level_mode_t lm;
		exr_tile_round_mode_t rm;

		exr_get_tile_descriptor(ctx, 0, &tw, &th, &lm, &rm);
	}
	for (int32_t n = 0, count = 0; exr_get_chunk_count(ctx, 0, &count) == 0 &&
	     n < count; n++) {
		exr_chunk_info_t ci;
		int x0 = 0, y0;

		if (st == EXR_STORAGE_TILED) {
			int ntx = (int)((info.w + tw - 1) / tw);

			assert_int_equal(exr_read_tile_chunk_info(ctx, 0, n % ntx, n / ntx,
								  0, 0, &ci), 0);
			x0 = (n % ntx) * (int)tw;
			y0 = (n / ntx) * (int)th;
		} else {
			int32_t lines = 1;

			exr_get_scanlines_per_chunk(ctx, 0, &lines);
			assert_int_equal(exr_read_scanline_chunk_info(ctx, 0, n * lines, &ci), 0);
			y0 = n * lines;
		}
		assert_int_equal(first ? exr_decoding_initialize(ctx, 0, &ci, &dec)
				       : exr_decoding_update(ctx, 0, &ci, &dec), 0);
		for (int i = 0; i < dec.channel_count; i++) {
			exr_coding_channel_info_t *ch = &dec.channels[i];

			ch->decode_to_ptr = (uint8_t *)(planes + (size_t)i * info.w * info.h +
							(size_t)y0 * info.w + x0);
			ch->user_bytes_per_element = 4;
			ch->user_data_type = EXR_PIXEL_FLOAT;
			ch->user_pixel_stride = 4;
			ch->user_line_stride = info.w * 4;
		}
		if (first) {
			assert_int_equal(exr_decoding_choose_default_routines(ctx, 0, &dec), 0);
			decompress = dec.decompress_fn;
		}
		first = 0;
		/* a chunk stored as it is (B44 of floats): not decompressed, as
		 * the C++ library reads it (OpenEXRCore 3.1.5 scrambles it) */
		dec.decompress_fn = ci.packed_size == ci.unpacked_size ? NULL : decompress;
		assert_int_equal(exr_decoding_run(ctx, 0, &dec), 0);
	}
	exr_decoding_destroy(ctx, &dec);
	exr_finish(&ctx);
	for (int y = 0; y < info.h; y++) {
		for (int x = 0; x < info.w; x++)
			for (int k = 0; k < c; k++)
				row[x * c + k] = planes[(size_t)want[k] * info.w * info.h +
							(size_t)y * info.w + x];
		lb_guide_put_row(g, y, row, c, cv);
	}
	lb_guide_index(g);
	free(planes);
	free(row);
	return g;
}

static void
assert_same_guide(const lb_guide *a, const lb_guide *b, const char *what)
{
	size_t n = (size_t)a->w * a->h;

	if (a->w != b->w || a->h != b->h || a->nfg != b->nfg ||
	    a->has_alpha != b->has_alpha ||
	    memcmp(a->n, b->n, n * 3 * sizeof(float)) != 0 ||
	    memcmp(a->alpha, b->alpha, n * sizeof(float)) != 0 ||
	    memcmp(a->fg, b->fg, a->nfg * sizeof(uint32_t)) != 0 ||
	    memcmp(&a->stats, &b->stats, sizeof a->stats) != 0)
		fail_msg("%s: the guides differ", what);
}

/* The last ZIP chunk of buf (len bytes, a scanline file written to
 * fx->dir/name) from the library's offset table: its data's offset and
 * packed and decoded sizes. */
static void
last_chunk(fixture *fx, const unsigned char *buf, size_t len, const char *name,
	   uint64_t *off, uint64_t *packed, uint64_t *size)
{
	exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
	exr_context_t ctx = NULL;
	exr_chunk_info_t ci;
	char path[128];

	snprintf(path, sizeof path, "%s/%s", fx->dir, name);
	tu_put_file(path, buf, len);
	assert_int_equal(exr_start_read(&ctx, path, &init), EXR_ERR_SUCCESS);
	assert_int_equal(exr_read_scanline_chunk_info(ctx, 0, H - 1, &ci),
			 EXR_ERR_SUCCESS);
	*off = ci.data_offset;
	*packed = ci.packed_size;
	*size = ci.unpacked_size;
	exr_finish(&ctx);
}

/* A ZIP chunk (libdeflate's zlib decompressor) decodes only as one zlib
 * stream of exactly its decoded size with its checksum: a stream one byte
 * short or long, a wrong Adler-32 or zlib header, a stream cut short are
 * the library's "unable to decompress" error, on 1 and 2 threads; the
 * same bytes compressed otherwise (libdeflate's level 12, not the
 * writer's zlib) give the same guide. */
static void
test_zip_streams(void **state)
{
	fixture *fx = *state;
	static const char want[] = "OpenEXR decode: Decode pipeline unable to decompress data";
	size_t len;
	unsigned char *buf = blender_file(fx, EXR_COMPRESSION_ZIP, 0, 0, &len);
	unsigned char *bad = malloc(len + 64), *raw, *z;
	uint64_t off, packed, size;
	struct libdeflate_decompressor *d = libdeflate_alloc_decompressor();
	struct libdeflate_compressor *c = libdeflate_alloc_compressor(12);
	lb_guide *ref, *g;
	lb_error err;

	assert_non_null(buf);
	assert_non_null(bad);
	assert_non_null(d);
	assert_non_null(c);
	last_chunk(fx, buf, len, "zip.exr", &off, &packed, &size);
	assert_true(off + packed == len);	/* the last chunk ends the file */
	raw = malloc(size + 1);
	z = malloc(size + 1024);
	assert_non_null(raw);
	assert_non_null(z);
	assert_int_equal(libdeflate_zlib_decompress(d, buf + off, packed, raw, size,
						    NULL), LIBDEFLATE_SUCCESS);
	raw[size] = raw[size - 1];
	ref = lb_exr_decode_guide(buf, len, 0, NULL, NULL, NULL, &err);
	assert_non_null(ref);
	/* variant v: 0 the bytes recompressed, 1 one short, 2 one long, 3 the
	 * Adler-32 off, 4 the zlib header's check bits off, 5 cut short */
	for (int v = 0; v < 6; v++) {
		size_t n = v == 1 ? size - 1 : v == 2 ? size + 1 : size;
		size_t zl = libdeflate_zlib_compress(c, raw, n, z, size + 1024);
		uint32_t zp;

		assert_true(zl > 6 && zl <= packed + 32);
		if (v == 3)
			z[zl - 1] ^= 0x01;
		if (v == 4)
			z[1] ^= 0x01;
		if (v == 5)
			zl -= 8;
		/* the chunk's packed size (little-endian, just before its
		 * data), then its data, the file ending with it */
		memcpy(bad, buf, off);
		zp = (uint32_t)zl;
		for (int k = 0; k < 4; k++)
			bad[off - 4 + k] = (unsigned char)(zp >> (8 * k));
		memcpy(bad + off, z, zl);
		for (int t = 1; t <= 2; t++) {
			char what[64];

			snprintf(what, sizeof what, "variant %d, %d threads", v, t);
			g = lb_exr_decode_guide_threads(bad, off + zl, 0, NULL, NULL, t,
							NULL, &err);
			if (v == 0) {
				if (g == NULL)
					fail_msg("%s: %s", what, err.msg);
				assert_same_guide(g, ref, what);
				lb_guide_free(g);
				continue;
			}
			if (g != NULL)
				fail_msg("%s decoded", what);
			assert_int_equal(err.code, LB_EFORMAT);
			assert_string_equal(err.msg, want);
		}
	}
	lb_guide_free(ref);
	libdeflate_free_compressor(c);
	libdeflate_free_decompressor(d);
	free(z);
	free(raw);
	free(bad);
	free(buf);
}

/* Every layout, compression and conversion: the guide bit for bit as the
 * library's own unpacking gives it, on 1, 2, 3 and 8 threads; and a
 * damaged file's error the same on every count. */
static void
test_threads_and_reference(void **state)
{
	fixture *fx = *state;
	static const exr_compression_t comps[] = {
		EXR_COMPRESSION_NONE, EXR_COMPRESSION_RLE, EXR_COMPRESSION_ZIPS,
		EXR_COMPRESSION_ZIP, EXR_COMPRESSION_PIZ, EXR_COMPRESSION_PXR24,
		EXR_COMPRESSION_B44
	};
	lb_guide_conv cvs[3];

	memset(cvs, 0, sizeof cvs);
	cvs[0].signed_values = 1;
	cvs[0].fg_by_length = 1;
	cvs[1].signed_values = 1;
	cvs[1].unpremultiply = 1;
	cvs[1].flip_y = 1;
	cvs[2].perspective = 1;
	cvs[2].tan_half_fov = 0.5;
	for (size_t ci = 0; ci < sizeof comps / sizeof comps[0]; ci++)
		for (int lay = 0; lay < 4; lay++) {
			size_t len;
			unsigned char *buf;
			tx_chan rgba[] = {
				{ "A", 1, fx->s.a }, { "B", lay & 1, fx->s.nz },
				{ "G", 1, fx->s.ny }, { "R", 1, fx->s.nx },
			};
			tx_part p = { NULL, rgba, 4, { 0, 0, 0, 0 }, comps[ci], lay == 3,
				      16, 8, 0 };
			lb_error err;

			buf = lay >= 2 ? blender_file(fx, comps[ci], lay == 2, lay == 3, &len)
				       : write_read(fx, "rgba.exr", W, H, &p, 1, &len);
			if (buf == NULL)
				continue;
			for (int k = 0; k < 3; k++) {
				lb_guide *ref = reference_guide(buf, len, NULL, &cvs[k]);

				for (int t = 1; t <= 8; t += t < 3 ? 1 : 5) {
					char what[96];
					lb_guide *g = lb_exr_decode_guide_threads(buf, len, 0,
										  NULL, &cvs[k],
										  t, NULL, &err);

					if (g == NULL)
						fail_msg("%s", err.msg);
					snprintf(what, sizeof what, "compression %d, layout %d, conversion %d, %d threads",
						 (int)comps[ci], lay, k, t);
					assert_same_guide(g, ref, what);
					lb_guide_free(g);
				}
				lb_guide_free(ref);
			}
			/* a damaged chunk near the end: the same error */
			if (comps[ci] != EXR_COMPRESSION_NONE) {
				char first[LB_ERROR_MSG_MAX];

				buf[len - 9] ^= 0x5a;
				for (int t = 1; t <= 8; t++) {
					lb_guide *g = lb_exr_decode_guide_threads(buf, len, 0,
										  NULL, NULL, t,
										  NULL, &err);

					if (g != NULL) {	/* the damage decoded */
						lb_guide_free(g);
						snprintf(err.msg, sizeof err.msg, "ok");
					}
					if (t == 1)
						snprintf(first, sizeof first, "%s", err.msg);
					else
						assert_string_equal(err.msg, first);
				}
			}
			free(buf);
		}
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup_teardown(test_blender_layer, setup, teardown),
		cmocka_unit_test(test_decode_steps),
		cmocka_unit_test_setup_teardown(test_threads_and_reference, setup, teardown),
		cmocka_unit_test_setup_teardown(test_compressions, setup, teardown),
		cmocka_unit_test_setup_teardown(test_zip_streams, setup, teardown),
		cmocka_unit_test_setup_teardown(test_data_window, setup, teardown),
		cmocka_unit_test_setup_teardown(test_multipart, setup, teardown),
		cmocka_unit_test_setup_teardown(test_conventions, setup, teardown),
		cmocka_unit_test(test_perspective),
		cmocka_unit_test_setup_teardown(test_limits_and_damage, setup, teardown),
		cmocka_unit_test_setup_teardown(test_position, setup, teardown),
		cmocka_unit_test_setup_teardown(test_channel_order, setup, teardown),
		cmocka_unit_test_setup_teardown(test_tiny, setup, teardown),
		cmocka_unit_test_setup_teardown(test_uint_normals, setup, teardown),
		cmocka_unit_test_setup_teardown(test_levels, setup, teardown),
		cmocka_unit_test_setup_teardown(test_chunk_caps, setup, teardown),
		cmocka_unit_test_setup_teardown(test_chunk_ratio, setup, teardown),
		cmocka_unit_test_setup_teardown(test_part_limits, setup, teardown),
		cmocka_unit_test_setup_teardown(test_layout, setup, teardown),
		cmocka_unit_test_setup_teardown(test_verify_until, setup, teardown),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
