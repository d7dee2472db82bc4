/* The animation writer (src/io/anim*.c): format names, the checks before
 * anything is allocated, every raster kind into every format, the frame
 * timing, and failures that name the file. The WebP output is decoded back
 * with libwebp's own decoder (WebPAnimDecoder, libwebpdemux): frames pixel
 * for pixel, timestamps to the millisecond. The other formats are decoded
 * independently by tests/cli/test_anim.sh (ffprobe, ffmpeg, Pillow). */
#include "testutil.h"

#include <errno.h>

#include <webp/demux.h>

#include "io/anim.h"
#include "io/file.h"

static char tmpdir[64];

static int
setup_dir(void **state)
{
	(void)state;
	return tu_tmpdir_new(tmpdir, sizeof tmpdir, "anim");
}

static int
teardown_dir(void **state)
{
	(void)state;
	tu_rm_rf(tmpdir);
	return 0;
}

static void
tmp_path(char *out, size_t n, const char *name)
{
	assert_true(snprintf(out, n, "%s/%s", tmpdir, name) < (int)n);
}

static int
exists(const char *path)
{
	struct stat st;

	return stat(path, &st) == 0;
}

static void
test_format_names(void **state)
{
	static const char *const names[] = { "webp", "mp4", "webm", "gif" };
	static const char *const mimes[] = { "image/webp", "video/mp4",
					     "video/webm", "image/gif" };
	lb_anim_format f = LB_ANIM_GIF;
	lb_error err;

	(void)state;
	for (int i = 0; i < LB_ANIM_NFORMATS; i++) {
		assert_string_equal(lb_anim_format_name((lb_anim_format)i), names[i]);
		assert_string_equal(lb_anim_mime((lb_anim_format)i), mimes[i]);
		assert_int_equal(lb_anim_format_parse(names[i], &f, NULL), 0);
		assert_int_equal(f, i);
	}
	assert_null(lb_anim_format_name(LB_ANIM_NFORMATS));
	assert_null(lb_anim_mime((lb_anim_format)-1));

	assert_int_equal(lb_anim_format_parse("WebM", &f, NULL), 0);
	assert_int_equal(f, LB_ANIM_WEBM);
	lb_error_clear(&err);
	f = LB_ANIM_MP4;
	assert_int_equal(lb_anim_format_parse("png", &f, &err), -1);
	assert_int_equal(err.code, LB_EINVAL);
	assert_int_equal(f, LB_ANIM_MP4);	/* untouched */
	assert_non_null(strstr(err.msg, "'png'"));
	assert_non_null(strstr(err.msg, "webp, mp4, webm, gif"));

	assert_int_equal(lb_anim_format_from_path("out/shot.GIF", &f, NULL), 0);
	assert_int_equal(f, LB_ANIM_GIF);
	assert_int_equal(lb_anim_format_from_path("a.b/c.mp4", &f, NULL), 0);
	assert_int_equal(f, LB_ANIM_MP4);
	lb_error_clear(&err);
	assert_int_equal(lb_anim_format_from_path("a.webp/noext", &f, &err), -1);
	assert_int_equal(err.code, LB_EINVAL);
	assert_non_null(strstr(err.msg, "a.webp/noext"));
	assert_non_null(strstr(err.msg, "no file extension"));
	lb_error_clear(&err);
	assert_int_equal(lb_anim_format_from_path("x.avi", &f, &err), -1);
	assert_non_null(strstr(err.msg, "x.avi"));
	assert_non_null(strstr(err.msg, ".webp, .mp4, .webm, .gif"));
}

static void
test_opts_defaults(void **state)
{
	lb_anim_opts o;

	(void)state;
	memset(&o, 0x5a, sizeof o);
	lb_anim_opts_init(&o);
	assert_int_equal(o.format, LB_ANIM_WEBP);
	assert_true(o.fps == 24);
	assert_int_equal(o.quality, -1);
	assert_int_equal(o.background[0], 255);
	assert_int_equal(o.background[1], 255);
	assert_int_equal(o.background[2], 255);
	assert_int_equal(o.loop, 0);
}

/* lb_anim_open refuses `o` at w x h with LB_EINVAL, a message containing
 * `want`, and no file. */
static void
refused(int w, int h, const lb_anim_opts *o, const char *want)
{
	char path[128];
	lb_error err;

	tmp_path(path, sizeof path, "refused");
	lb_error_clear(&err);
	assert_null(lb_anim_open(path, w, h, o, &err));
	assert_int_equal(err.code, LB_EINVAL);
	if (strstr(err.msg, want) == NULL)
		fail_msg("message '%s' lacks '%s'", err.msg, want);
	assert_false(exists(path));
}

static void
test_open_refusals(void **state)
{
	lb_anim_opts o;

	(void)state;
	lb_anim_opts_init(&o);
	refused(0, 8, &o, "0x8");
	refused(8, -1, &o, "8x-1");
	refused(65536, 8, &o, "1..65535");
	o.fps = 0;
	refused(8, 8, &o, "fps");
	o.fps = NAN;
	refused(8, 8, &o, "fps");
	o.fps = 2000;
	refused(8, 8, &o, "at most 1000");
	lb_anim_opts_init(&o);
	o.quality = 101;
	refused(8, 8, &o, "0..100");
	o.quality = -2;
	refused(8, 8, &o, "0..100");
	lb_anim_opts_init(&o);
	o.loop = -1;
	refused(8, 8, &o, "loop");
	lb_anim_opts_init(&o);
	o.format = LB_ANIM_GIF;
	o.fps = 60;
	refused(8, 8, &o, "at most 50 fps");
	lb_anim_opts_init(&o);
	o.format = LB_ANIM_MP4;
	refused(20000, 16, &o, "16384");
	o.format = (lb_anim_format)7;
	refused(8, 8, &o, "unknown animation format");
}

/* Frame i of a 33 x 21 animation (odd sizes: the videos pad) in one of the
 * five raster kinds, i mod 5: gray8, gray+alpha 16, RGB8, RGBA16, RGBA8;
 * a disc moving right over a gradient, transparent around it. */
static lb_raster *
make_frame(int i, int w, int h)
{
	static const int kinds[5][2] = { { 1, 8 }, { 2, 16 }, { 3, 8 }, { 4, 16 },
					 { 4, 8 } };
	int c = kinds[i % 5][0], depth = kinds[i % 5][1];
	lb_raster *r = lb_raster_new(w, h, c, depth, NULL);

	assert_non_null(r);
	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			double dx = x - (4 + 3 * i), dy = y - h / 2.0;
			int in = dx * dx + dy * dy < 36;
			unsigned v[4] = { (unsigned)(x * 255 / (w - 1)),
					  (unsigned)(y * 255 / (h - 1)),
					  (unsigned)((x + y + 40 * i) % 256),
					  in ? 255u : (x < 3 ? 128u : 0u) };

			for (int k = 0; k < c; k++) {
				unsigned s = c <= 2 ? (k == 0 ? v[0] : v[3]) :
					     v[k];

				if (depth == 8)
					r->data[(size_t)y * r->stride + (size_t)x * c + k] =
						(unsigned char)s;
				else
					((uint16_t *)(r->data + (size_t)y * r->stride))
						[(size_t)x * c + k] = (uint16_t)(s * 257);
			}
		}
	return r;
}

/* The RGBA8 a frame of make_frame stands for. */
static void
expected_rgba(const lb_raster *r, int x, int y, unsigned char out[4])
{
	int c = r->channels;
	unsigned s[4] = { 0, 0, 0, 0 };

	for (int k = 0; k < c; k++)
		s[k] = r->depth == 8 ?
		       r->data[(size_t)y * r->stride + (size_t)x * c + k] :
		       ((const uint16_t *)(r->data + (size_t)y * r->stride))
			       [(size_t)x * c + k] / 257u;
	if (c <= 2) {
		out[0] = out[1] = out[2] = (unsigned char)s[0];
		out[3] = c == 2 ? (unsigned char)s[1] : 255;
	} else {
		for (int k = 0; k < 3; k++)
			out[k] = (unsigned char)s[k];
		out[3] = c == 4 ? (unsigned char)s[3] : 255;
	}
}

static unsigned char *
slurp(const char *path, size_t *len)
{
	unsigned char *buf = NULL;
	lb_error err;

	lb_error_clear(&err);
	if (lb_file_read(path, (size_t)1 << 28, &buf, len, &err) < 0)
		fail_msg("%s", err.msg);
	return buf;
}

/* Write `n` frames of make_frame in format f to `name`; returns the path
 * in a static buffer. A frame of the wrong size is refused on the way and
 * the writer goes on. */
static const char *
write_anim(lb_anim_format f, const char *name, int n, double fps, int w, int h)
{
	static char path[128];
	lb_anim_opts o;
	lb_anim *a;
	lb_error err;
	lb_raster *bad;

	tmp_path(path, sizeof path, name);
	lb_anim_opts_init(&o);
	o.format = f;
	o.fps = fps;
	lb_error_clear(&err);
	a = lb_anim_open(path, w, h, &o, &err);
	if (a == NULL)
		fail_msg("%s: %s", lb_anim_format_name(f), err.msg);
	assert_true(exists(path));
	for (int i = 0; i < n; i++) {
		lb_raster *r = make_frame(i, w, h);

		if (lb_anim_add(a, r, &err) < 0)
			fail_msg("%s: frame %d: %s", lb_anim_format_name(f), i, err.msg);
		lb_raster_free(r);
		if (i == 1) {
			bad = lb_raster_new(w + 1, h, 4, 8, NULL);
			assert_int_equal(lb_anim_add(a, bad, &err), -1);
			assert_int_equal(err.code, LB_EINVAL);
			assert_non_null(strstr(err.msg, "frame 2 is"));
			lb_raster_free(bad);
			bad = lb_raster_new(w, h, 4, 8, NULL);
			bad->depth = 12;
			assert_int_equal(lb_anim_add(a, bad, &err), -1);
			assert_non_null(strstr(err.msg, "12 bits"));
			lb_raster_free(bad);
		}
	}
	if (lb_anim_close(a, &err) < 0)
		fail_msg("%s: close: %s", lb_anim_format_name(f), err.msg);
	return path;
}

static void
test_every_format_writes(void **state)
{
	static const struct {
		lb_anim_format f;
		size_t at;
		const char *magic;
		size_t len;
	} want[] = {
		{ LB_ANIM_WEBP, 8, "WEBP", 4 },
		{ LB_ANIM_MP4, 4, "ftyp", 4 },
		{ LB_ANIM_WEBM, 0, "\x1a\x45\xdf\xa3", 4 },
		{ LB_ANIM_GIF, 0, "GIF89a", 6 },
	};

	(void)state;
	for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
		char name[32];
		const char *path;
		unsigned char *buf;
		size_t len;

		snprintf(name, sizeof name, "a.%s", lb_anim_format_name(want[i].f));
		path = write_anim(want[i].f, name, 7, 24, 33, 21);
		buf = slurp(path, &len);
		assert_true(len > 100);
		if (memcmp(buf + want[i].at, want[i].magic, want[i].len) != 0)
			fail_msg("%s does not start as a %s file", path,
				 lb_anim_format_name(want[i].f));
		free(buf);
	}
}

/* Decode the WebP with libwebp's demuxer: every frame equals its source
 * in RGBA, and frame i ends at round((i + 1) * 1000 / fps) ms. */
static void
check_webp(const char *path, int n, double fps, int w, int h)
{
	WebPAnimDecoderOptions dop;
	WebPAnimDecoder *dec;
	WebPAnimInfo info;
	WebPData data;
	size_t len;
	unsigned char *buf = slurp(path, &len);

	data.bytes = buf;
	data.size = len;
	assert_true(WebPAnimDecoderOptionsInit(&dop));
	dop.color_mode = MODE_RGBA;	/* straight alpha */
	dec = WebPAnimDecoderNew(&data, &dop);
	assert_non_null(dec);
	assert_true(WebPAnimDecoderGetInfo(dec, &info));
	assert_int_equal(info.canvas_width, w);
	assert_int_equal(info.canvas_height, h);
	assert_int_equal(info.frame_count, n);
	assert_int_equal(info.loop_count, 0);
	for (int i = 0; i < n; i++) {
		uint8_t *px;
		int ts;
		lb_raster *src = make_frame(i, w, h);

		assert_true(WebPAnimDecoderGetNext(dec, &px, &ts));
		assert_int_equal(ts, (int)llround((i + 1) * 1000.0 / fps));
		for (int y = 0; y < h; y++)
			for (int x = 0; x < w; x++) {
				unsigned char e[4];
				const uint8_t *g = px + ((size_t)y * w + x) * 4;

				expected_rgba(src, x, y, e);
				if (memcmp(e, g, 4) != 0)
					fail_msg("frame %d (%d,%d): %u,%u,%u,%u, expected %u,%u,%u,%u",
						 i, x, y, g[0], g[1], g[2], g[3],
						 e[0], e[1], e[2], e[3]);
			}
		lb_raster_free(src);
	}
	assert_false(WebPAnimDecoderHasMoreFrames(dec));
	WebPAnimDecoderDelete(dec);
	free(buf);
}

static void
test_webp_lossless_and_timed(void **state)
{
	(void)state;
	check_webp(write_anim(LB_ANIM_WEBP, "a.webp", 7, 24, 33, 21), 7, 24, 33, 21);
	/* NTSC film rate: durations of 41 and 42 ms adding up to the length */
	check_webp(write_anim(LB_ANIM_WEBP, "b.webp", 10, 23.976, 16, 9), 10,
		   23.976, 16, 9);
}

static void
test_close_and_abort(void **state)
{
	char path[128];
	lb_anim_opts o;
	lb_anim *a;
	lb_error err;

	(void)state;
	lb_anim_abort(NULL);
	lb_anim_opts_init(&o);
	for (int f = 0; f < LB_ANIM_NFORMATS; f++) {
		o.format = (lb_anim_format)f;
		tmp_path(path, sizeof path, "empty");
		lb_error_clear(&err);
		a = lb_anim_open(path, 8, 8, &o, &err);
		assert_non_null(a);
		assert_int_equal(lb_anim_close(a, &err), -1);
		assert_int_equal(err.code, LB_EINVAL);
		assert_non_null(strstr(err.msg, "at least one frame"));
		assert_non_null(strstr(err.msg, path));

		/* abort after a frame: nothing leaks (valgrind, ASan) */
		a = lb_anim_open(path, 8, 8, &o, &err);
		assert_non_null(a);
		{
			lb_raster *r = lb_raster_new(8, 8, 3, 8, NULL);

			assert_int_equal(lb_anim_add(a, r, &err), 0);
			lb_raster_free(r);
		}
		lb_anim_abort(a);
		unlink(path);
	}
}

static void
test_unwritable_path(void **state)
{
	char path[128];
	lb_anim_opts o;
	lb_error err;

	(void)state;
	tmp_path(path, sizeof path, "no/such/folder/x");
	lb_anim_opts_init(&o);
	for (int f = 0; f < LB_ANIM_NFORMATS; f++) {
		o.format = (lb_anim_format)f;
		lb_error_clear(&err);
		assert_null(lb_anim_open(path, 8, 8, &o, &err));
		if (err.code != LB_EIO)
			fail_msg("%s: code %d: %s", lb_anim_format_name(o.format),
				 err.code, err.msg);
		assert_non_null(strstr(err.msg, path));
	}
}

static void
test_temp_and_commit(void **state)
{
	char path[128], *tmp = NULL;
	lb_error err;
	unsigned char *buf;
	size_t len;
	FILE *f;

	(void)state;
	tmp_path(path, sizeof path, "final.webp");
	lb_error_clear(&err);
	assert_int_equal(lb_file_temp_beside(path, &tmp, &err), 0);
	assert_non_null(strstr(tmp, "/.final.webp."));
	assert_true(exists(tmp));
	f = fopen(tmp, "wb");
	assert_non_null(f);
	fputs("new", f);
	fclose(f);
	assert_false(exists(path));
	assert_int_equal(lb_file_commit(tmp, path, &err), 0);
	assert_false(exists(tmp));
	buf = slurp(path, &len);
	assert_int_equal(len, 3);
	assert_memory_equal(buf, "new", 3);
	free(buf);
	free(tmp);

	/* a failed commit removes the temporary file */
	tmp = NULL;
	assert_int_equal(lb_file_temp_beside(path, &tmp, &err), 0);
	tmp_path(path, sizeof path, "no/such/folder/x.gif");
	assert_int_equal(lb_file_commit(tmp, path, &err), -1);
	assert_non_null(strstr(err.msg, path));
	assert_false(exists(tmp));
	free(tmp);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_format_names),
		cmocka_unit_test(test_opts_defaults),
		cmocka_unit_test_setup_teardown(test_open_refusals, setup_dir,
						teardown_dir),
		cmocka_unit_test_setup_teardown(test_every_format_writes,
						setup_dir, teardown_dir),
		cmocka_unit_test_setup_teardown(test_webp_lossless_and_timed,
						setup_dir, teardown_dir),
		cmocka_unit_test_setup_teardown(test_close_and_abort, setup_dir,
						teardown_dir),
		cmocka_unit_test_setup_teardown(test_unwritable_path, setup_dir,
						teardown_dir),
		cmocka_unit_test_setup_teardown(test_temp_and_commit, setup_dir,
						teardown_dir),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
