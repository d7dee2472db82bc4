/* liblitblit's public API (include/litblit/), as a program sees it: only
 * <litblit/litblit.h>, linked with the shared library. Settings by key
 * and by document, inputs from memory and pixels, renders and their
 * pixels, layers and depths, many threads on one renderer, sequences,
 * and the reports' errors and warnings. */
#include <math.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include <litblit/litblit.h>

#define SIDE 96

static void
assert_contains(const char *s, const char *part)
{
	if (s == NULL || strstr(s, part) == NULL)
		fail_msg("'%s' does not contain '%s'", s ? s : "(NULL)", part);
}

/* A lit sphere painted in a few tones with a stripe texture: opaque in
 * the disc, transparent outside. */
static uint8_t *
painting(int n)
{
	uint8_t *px = calloc((size_t)n * n * 4, 1);

	for (int y = 0; y < n; y++)
		for (int x = 0; x < n; x++) {
			double u = (x + 0.5) / n * 2 - 1, v = 1 - (y + 0.5) / n * 2;
			double r2 = u * u + v * v, z, l;
			uint8_t *p = px + ((size_t)y * n + x) * 4;

			if (r2 >= 1)
				continue;
			z = sqrt(1 - r2);
			l = fmax(0, 0.5 * u + 0.5 * v + 0.7 * z);
			l = l * (0.85 + 0.15 * ((x / 3 + y / 5) % 2));
			p[0] = (uint8_t)fmin(255, 40 + 200 * l);
			p[1] = (uint8_t)fmin(255, 30 + 150 * l);
			p[2] = (uint8_t)fmin(255, 90 + 80 * l);
			p[3] = 255;
		}
	return px;
}

/* A sphere's normal map, packed (n * 0.5 + 0.5), y up, a disc of radius
 * r of the w x h image; flip_y writes y down (a DirectX-style map). */
static uint8_t *
sphere_normals(int w, int h, double r, int flip_y)
{
	uint8_t *px = calloc((size_t)w * h * 4, 1);

	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			double u = (x + 0.5 - w / 2.0) / r, v = (h / 2.0 - y - 0.5) / r;
			double r2 = u * u + v * v;
			uint8_t *p = px + ((size_t)y * w + x) * 4;

			if (r2 >= 1)
				continue;
			if (flip_y)
				v = -v;
			p[0] = (uint8_t)lround((u * 0.5 + 0.5) * 255);
			p[1] = (uint8_t)lround((v * 0.5 + 0.5) * 255);
			p[2] = (uint8_t)lround((sqrt(1 - r2) * 0.5 + 0.5) * 255);
			p[3] = 255;
		}
	return px;
}

/* Those pixels as PNG bytes, through lb_write_png and a file. */
static unsigned char *
png_bytes(const uint8_t *px, int w, int h, size_t *len)
{
	char path[] = "/tmp/lb-test-lib-XXXXXX";
	int fd = mkstemp(path);
	unsigned char *buf;
	FILE *f;
	long n;

	assert_true(fd >= 0);
	close(fd);
	assert_int_equal(lb_write_png(path, px, w, h, (size_t)w * 4, 8, 1, NULL),
			 LB_STATUS_OK);
	f = fopen(path, "rb");
	assert_non_null(f);
	fseek(f, 0, SEEK_END);
	n = ftell(f);
	rewind(f);
	buf = malloc((size_t)n);
	assert_int_equal(fread(buf, 1, (size_t)n, f), (size_t)n);
	fclose(f);
	unlink(path);
	*len = (size_t)n;
	return buf;
}

static lb_normals *
normals_of(const uint8_t *px, int w, int h, lb_report *rep)
{
	size_t len;
	unsigned char *png = png_bytes(px, w, h, &len);
	lb_normals *m = lb_normals_decode(png, len, rep);

	free(png);
	return m;
}

typedef struct fixture {
	lb_report *rep;
	lb_settings *set;
	lb_exemplar *ex;
	lb_normals *map;
} fixture;

static int
setup(void **state)
{
	fixture *f = calloc(1, sizeof *f);
	uint8_t *paint = painting(SIDE), *nm = sphere_normals(64, 48, 22, 0);

	f->rep = lb_report_new();
	f->set = lb_settings_new();
	f->ex = lb_exemplar_from_rgba(paint, SIDE, SIDE, SIDE * 4, f->rep);
	f->map = normals_of(nm, 64, 48, f->rep);
	free(paint);
	free(nm);
	assert_non_null(f->ex);
	assert_non_null(f->map);
	assert_int_equal(lb_settings_set(f->set, "params.k", "12", f->rep), 0);
	assert_int_equal(lb_settings_set(f->set, "frames", "4", f->rep), 0);
	*state = f;
	return 0;
}

static int
teardown(void **state)
{
	fixture *f = *state;

	lb_normals_free(f->map);
	lb_exemplar_free(f->ex);
	lb_settings_free(f->set);
	lb_report_free(f->rep);
	free(f);
	return 0;
}

static void
test_version(void **state)
{
	(void)state;
	assert_string_equal(lb_version(), LITBLIT_VERSION);
	assert_true(LITBLIT_VERSION_NUMBER >= 100);
	assert_string_equal(lb_status_name(LB_STATUS_INVALID), "invalid");
	assert_string_equal(lb_status_name((lb_status)99), "unknown");
}

static void
get(const lb_settings *s, const char *key, const char *want)
{
	char buf[128];

	assert_int_equal(lb_settings_get(s, key, buf, sizeof buf, NULL), 0);
	assert_string_equal(buf, want);
}

static lb_settings *
from_json(const char *doc, lb_report *rep)
{
	return lb_settings_from_json(doc, strlen(doc), rep);
}

static void
test_settings(void **state)
{
	lb_settings *s = lb_settings_new(), *c;
	lb_report *rep = lb_report_new();
	char buf[4], *json;
	size_t n;

	(void)state;
	get(s, "params.k", "200");
	get(s, "sigma", "0.03");
	get(s, "mode", "multilayer");
	get(s, "layers", "final");
	get(s, "params.seed", "1");
	assert_int_equal(lb_settings_set(s, "k", "64", rep), LB_STATUS_OK);
	assert_int_equal(lb_settings_set(s, "layers", "final,base,labels", rep), 0);
	assert_int_equal(lb_settings_set(s, "guide.space", "world", rep), 0);
	assert_int_equal(lb_settings_set_number(s, "lighting.phi[1]", 45, rep), 0);
	get(s, "params.k", "64");
	get(s, "layers", "final,base,labels");
	get(s, "space", "world");
	get(s, "lighting.phi[1]", "45");
	assert_int_equal(lb_report_status(rep), LB_STATUS_OK);

	/* refusals name the key and what it takes; the value stays */
	assert_int_equal(lb_settings_set(s, "params.k", "5000", rep), LB_STATUS_INVALID);
	assert_string_equal(lb_report_message(rep), "params.k: must be an integer in 1..4096");
	assert_string_equal(lb_report_field(rep), "params.k");
	get(s, "params.k", "64");
	lb_report_clear(rep);
	assert_int_equal(lb_settings_set(s, "k", "ten", rep), LB_STATUS_INVALID);
	assert_string_equal(lb_report_message(rep), "params.k: 'ten' is not a number");
	lb_report_clear(rep);
	assert_int_equal(lb_settings_set(s, "mode", "watercolour", rep), LB_STATUS_INVALID);
	assert_contains(lb_report_message(rep), "mode: must be one of multilayer, litsphere, styleblit");
	lb_report_clear(rep);
	assert_int_equal(lb_settings_set(s, "params.kk", "1", rep), LB_STATUS_INVALID);
	assert_contains(lb_report_message(rep), "params.kk: no such setting");
	lb_report_clear(rep);
	assert_int_equal(lb_settings_set(s, "exemplar", "a.png", rep), LB_STATUS_INVALID);
	assert_contains(lb_report_message(rep), "exemplar: an input, not a setting");
	lb_report_clear(rep);
	assert_int_equal(lb_settings_set_number(s, "mode", 1, rep), LB_STATUS_INVALID);
	assert_contains(lb_report_message(rep), "mode: a choice, not a number");
	lb_report_clear(rep);
	assert_int_equal(lb_settings_set(s, "layers", "final,final", rep), LB_STATUS_INVALID);
	assert_contains(lb_report_message(rep), "listed twice");
	get(s, "layers", "final,base,labels");
	/* the first failure is the one a report keeps */
	lb_report_clear(rep);
	lb_settings_set(s, "k", "0", rep);
	lb_settings_set(s, "sigma", "7", rep);
	assert_contains(lb_report_message(rep), "params.k:");
	assert_int_equal(lb_settings_get(s, "mode", buf, sizeof buf, NULL), LB_STATUS_LIMIT);
	assert_string_equal(buf, "mul");

	/* the keys, and their help */
	for (n = 0; lb_settings_key(n) != NULL; n++)
		assert_non_null(lb_settings_help(lb_settings_key(n)));
	assert_true(n > 30);
	assert_string_equal(lb_settings_key(0), "frames");
	assert_null(lb_settings_help("nope"));

	/* a document back and forth, a copy */
	json = lb_settings_to_json(s);
	assert_non_null(json);
	assert_null(strstr(json, "\"exemplar\""));
	c = lb_settings_from_json(json, strlen(json), rep);
	free(json);
	assert_non_null(c);
	get(c, "params.k", "64");
	get(c, "layers", "final,base,labels");
	get(c, "guide.space", "world");
	lb_settings_free(c);
	/* exemplar_guide too, with no exemplar normal map in the document */
	assert_int_equal(lb_settings_set(s, "exemplar_guide.z", "away", rep), 0);
	json = lb_settings_to_json(s);
	c = lb_settings_from_json(json, strlen(json), rep);
	free(json);
	assert_non_null(c);
	get(c, "exemplar_guide.z", "away");
	lb_settings_free(c);
	c = lb_settings_copy(s);
	get(c, "lighting.phi[1]", "45");
	lb_settings_free(c);
	lb_report_clear(rep);
	c = from_json("{\"exemplar\": \"x.png\"}", rep);
	assert_null(c);
	assert_contains(lb_report_message(rep), "exemplar: the library takes its inputs");
	lb_report_clear(rep);
	c = from_json("{\"params\": {\"k\": 0}}", rep);
	assert_null(c);
	assert_string_equal(lb_report_message(rep), "params.k: must be an integer in 1..4096");
	lb_report_clear(rep);
	c = from_json("{\"params\": ", rep);
	assert_null(c);
	assert_int_equal(lb_report_status(rep), LB_STATUS_INVALID);
	lb_settings_free(s);
	lb_report_free(rep);
}

static void
test_inputs(void **state)
{
	lb_report *rep = lb_report_new();
	uint8_t *nm = sphere_normals(40, 30, 12, 0);

	(void)state;
	assert_null(lb_exemplar_decode("not a png at all", 16, rep));
	assert_int_equal(lb_report_status(rep), LB_STATUS_FORMAT);
	assert_contains(lb_report_message(rep), "exemplar: not a PNG");
	lb_report_clear(rep);
	assert_null(lb_normals_decode("GIF89a..........", 16, rep));
	assert_int_equal(lb_report_status(rep), LB_STATUS_FORMAT);
	assert_contains(lb_report_message(rep), "normals: not a PNG or OpenEXR file");
	lb_report_clear(rep);
	assert_null(lb_exemplar_load("/nonexistent/paint.png", rep));
	assert_int_equal(lb_report_status(rep), LB_STATUS_IO);
	assert_contains(lb_report_message(rep), "/nonexistent/paint.png");
	lb_report_clear(rep);
	assert_null(lb_exemplar_from_rgba(nm, 40, 30, 40, rep));
	assert_int_equal(lb_report_status(rep), LB_STATUS_INVALID);
	lb_report_clear(rep);
	{
		lb_normals *m = normals_of(nm, 40, 30, rep);

		assert_non_null(m);
		assert_int_equal(lb_normals_width(m), 40);
		assert_int_equal(lb_normals_height(m), 30);
		assert_int_equal(lb_normals_decode_position(m, "junk", 4, rep),
				 LB_STATUS_FORMAT);
		assert_contains(lb_report_message(rep), "guide.position:");
		lb_normals_free(m);
	}
	free(nm);
	lb_report_free(rep);
}

/* Frame f's final RGBA of a fresh buffer. */
static uint8_t *
render(const lb_renderer *r, int f)
{
	size_t stride = (size_t)lb_renderer_width(r) * 4;
	uint8_t *px = malloc(stride * lb_renderer_height(r));

	assert_int_equal(lb_renderer_render(r, f, px, stride, NULL), LB_STATUS_OK);
	return px;
}

static void
test_render(void **state)
{
	fixture *fx = *state;
	lb_renderer *r = lb_renderer_new(fx->set, fx->ex,
					 (const lb_normals *const *)&fx->map, 1,
					 fx->rep);
	uint8_t *a, *b;
	size_t n = 64 * 48 * 4, opaque = 0, lit = 0;

	assert_non_null(r);
	assert_int_equal(lb_report_status(fx->rep), LB_STATUS_OK);
	assert_int_equal(lb_renderer_frames(r), 4);
	assert_int_equal(lb_renderer_width(r), 64);
	assert_int_equal(lb_renderer_height(r), 48);
	a = render(r, 0);
	b = render(r, 3);
	/* transparent around the figure, opaque and painted on it */
	assert_int_equal(a[3], 0);
	for (size_t i = 0; i < n; i += 4) {
		opaque += a[i + 3] == 255;
		lit += a[i + 3] == 255 && a[i] + a[i + 1] + a[i + 2] > 90;
	}
	assert_true(opaque > 1200);
	assert_true(lit > opaque / 2);
	/* the light moved between the first frame and the last */
	assert_memory_not_equal(a, b, n);
	/* a frame is the same every time */
	free(b);
	b = render(r, 0);
	assert_memory_equal(a, b, n);
	/* the wrong frame, buffer or layer */
	assert_int_equal(lb_renderer_render(r, 4, b, 64 * 4, fx->rep), LB_STATUS_INVALID);
	assert_contains(lb_report_message(fx->rep), "frame 4 is not one of the job's frames 0..3");
	lb_report_clear(fx->rep);
	assert_int_equal(lb_renderer_render(r, 0, b, 63 * 4, fx->rep), LB_STATUS_INVALID);
	assert_contains(lb_report_message(fx->rep), "stride");
	lb_report_clear(fx->rep);
	assert_int_equal(lb_renderer_render_layer(r, 0, "base", b, 64 * 4, 8, fx->rep),
			 LB_STATUS_INVALID);
	assert_contains(lb_report_message(fx->rep), "do not hold 'base'");
	lb_report_clear(fx->rep);
	assert_int_equal(lb_renderer_render_layer(r, 0, "shadow", b, 64 * 4, 8, fx->rep),
			 LB_STATUS_INVALID);
	assert_contains(lb_report_message(fx->rep), "'shadow' is not a layer");
	lb_report_clear(fx->rep);
	free(a);
	free(b);
	lb_renderer_free(r);
}

static void
test_layers(void **state)
{
	fixture *fx = *state;
	lb_renderer *r;
	uint8_t *p8 = malloc(64 * 48 * 4), *lab = malloc(64 * 48 * 8);
	uint16_t *p16 = malloc(64 * 48 * 8);
	int labels = 0;

	assert_int_equal(lb_settings_set(fx->set, "layers", "final,base,labels", fx->rep), 0);
	r = lb_renderer_new(fx->set, fx->ex, (const lb_normals *const *)&fx->map, 1, fx->rep);
	assert_non_null(r);
	/* an 8-bit layer at 16 bits is each sample times 257 */
	assert_int_equal(lb_renderer_render(r, 1, p8, 64 * 4, NULL), 0);
	assert_int_equal(lb_renderer_render_layer(r, 1, "final", p16, 64 * 8, 16, NULL), 0);
	for (size_t i = 0; i < 64 * 48 * 4; i++)
		assert_int_equal(p16[i], p8[i] * 257);
	assert_int_equal(lb_renderer_render_layer(r, 1, "base", p8, 64 * 4, 8, NULL), 0);
	/* labels: the cluster id + 1 on the figure, 0 around it, opaque */
	assert_int_equal(lb_renderer_render_layer(r, 1, "labels", lab, 64 * 8, 16, NULL), 0);
	for (size_t i = 0; i < 64 * 48; i++) {
		const uint16_t *q = (const uint16_t *)lab + i * 4;

		assert_int_equal(q[0], q[1]);
		assert_int_equal(q[3], 65535);
		if (q[0] > labels)
			labels = q[0];
	}
	assert_true(labels >= 2 && labels <= 12);
	lb_renderer_free(r);
	free(p8);
	free(p16);
	free(lab);
}

typedef struct job {
	const lb_renderer *r;
	int f;
	uint8_t *px;
	lb_status st;
} job;

static void *
run(void *v)
{
	job *j = v;
	lb_report *rep = lb_report_new();

	j->px = malloc(64 * 48 * 4);
	j->st = lb_renderer_render(j->r, j->f, j->px, 64 * 4, rep);
	lb_report_free(rep);
	return NULL;
}

/* Four threads on one renderer give the frames one thread gives. */
static void
test_threads(void **state)
{
	fixture *fx = *state;
	lb_renderer *r = lb_renderer_new(fx->set, fx->ex,
					 (const lb_normals *const *)&fx->map, 1, NULL);
	pthread_t t[4];
	job j[4];

	assert_non_null(r);
	for (int i = 0; i < 4; i++) {
		j[i] = (job){ r, i, NULL, LB_STATUS_INTERNAL };
		assert_int_equal(pthread_create(&t[i], NULL, run, &j[i]), 0);
	}
	for (int i = 0; i < 4; i++) {
		uint8_t *one;

		pthread_join(t[i], NULL);
		assert_int_equal(j[i].st, LB_STATUS_OK);
		one = render(r, i);
		assert_memory_equal(one, j[i].px, 64 * 48 * 4);
		free(one);
		free(j[i].px);
	}
	lb_renderer_free(r);
}

static void
test_sequence(void **state)
{
	fixture *fx = *state;
	uint8_t *n1 = sphere_normals(64, 48, 18, 0), *n2 = sphere_normals(60, 48, 18, 0);
	lb_normals *maps[3] = { fx->map, normals_of(n1, 64, 48, NULL), NULL };
	lb_settings *s = lb_settings_new();
	lb_renderer *r;
	uint8_t *a, *b;

	/* frames follow the maps */
	r = lb_renderer_new(s, fx->ex, (const lb_normals *const *)maps, 2, fx->rep);
	assert_non_null(r);
	assert_int_equal(lb_renderer_frames(r), 2);
	a = render(r, 0);
	b = render(r, 1);
	assert_memory_not_equal(a, b, 64 * 48 * 4);
	free(a);
	free(b);
	lb_renderer_free(r);
	/* every map of a sequence one size */
	maps[2] = normals_of(n2, 60, 48, NULL);
	assert_null(lb_renderer_new(s, fx->ex, (const lb_normals *const *)maps, 3, fx->rep));
	assert_string_equal(lb_report_field(fx->rep), "normals[2]");
	assert_contains(lb_report_message(fx->rep), "is 60x48, but normals[0] (normals) is 64x48");
	lb_report_clear(fx->rep);
	/* frames said otherwise */
	assert_int_equal(lb_settings_set(s, "frames", "5", NULL), 0);
	assert_null(lb_renderer_new(s, fx->ex, (const lb_normals *const *)maps, 2, fx->rep));
	assert_contains(lb_report_message(fx->rep), "frames: a sequence of 2 normal maps renders 2 frames, not 5");
	lb_report_clear(fx->rep);
	lb_normals_free(maps[1]);
	lb_normals_free(maps[2]);
	lb_settings_free(s);
	free(n1);
	free(n2);
}

/* A map with y pointing down renders, with a warning naming guide.y. */
static void
test_warnings(void **state)
{
	fixture *fx = *state;
	uint8_t *nm = sphere_normals(64, 48, 22, 1);
	lb_normals *m = normals_of(nm, 64, 48, NULL);
	lb_renderer *r = lb_renderer_new(fx->set, fx->ex,
					 (const lb_normals *const *)&m, 1, fx->rep);
	int found = 0;

	assert_non_null(r);
	assert_int_equal(lb_report_status(fx->rep), LB_STATUS_OK);
	for (size_t i = 0; i < lb_report_warning_count(fx->rep); i++)
		found |= strstr(lb_report_warning(fx->rep, i), "guide.y") != NULL;
	if (!found)
		fail_msg("no warning names guide.y (%zu warnings, first '%s')",
			 lb_report_warning_count(fx->rep),
			 lb_report_warning(fx->rep, 0) ? lb_report_warning(fx->rep, 0) : "");
	assert_null(lb_report_warning(fx->rep, 99));
	lb_renderer_free(r);
	lb_normals_free(m);
	free(nm);
}

/* The exemplar's own normal map: renders; a map of another size is the
 * exemplar_normals input's error. */
static void
test_exemplar_normals(void **state)
{
	fixture *fx = *state;
	uint8_t *own = sphere_normals(SIDE, SIDE, SIDE / 2.0, 0);
	uint8_t *small = sphere_normals(40, 30, 12, 0);
	size_t len;
	unsigned char *png = png_bytes(own, SIDE, SIDE, &len);
	lb_renderer *r;
	uint8_t *a;

	assert_int_equal(lb_exemplar_decode_normals(fx->ex, png, len, fx->rep), 0);
	free(png);
	r = lb_renderer_new(fx->set, fx->ex, (const lb_normals *const *)&fx->map,
			    1, fx->rep);
	assert_non_null(r);
	a = render(r, 0);
	assert_int_equal(a[3], 0);
	assert_int_equal(a[(24 * 64 + 32) * 4 + 3], 255);
	free(a);
	lb_renderer_free(r);
	png = png_bytes(small, 40, 30, &len);
	assert_int_equal(lb_exemplar_decode_normals(fx->ex, png, len, fx->rep), 0);
	free(png);
	assert_null(lb_renderer_new(fx->set, fx->ex,
				    (const lb_normals *const *)&fx->map, 1, fx->rep));
	assert_string_equal(lb_report_field(fx->rep), "exemplar_normals");
	assert_contains(lb_report_message(fx->rep), "exemplar_normals: ");
	assert_contains(lb_report_message(fx->rep), "40x30");
	free(own);
	free(small);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_version),
		cmocka_unit_test(test_settings),
		cmocka_unit_test(test_inputs),
		cmocka_unit_test_setup_teardown(test_render, setup, teardown),
		cmocka_unit_test_setup_teardown(test_layers, setup, teardown),
		cmocka_unit_test_setup_teardown(test_threads, setup, teardown),
		cmocka_unit_test_setup_teardown(test_sequence, setup, teardown),
		cmocka_unit_test_setup_teardown(test_warnings, setup, teardown),
		cmocka_unit_test_setup_teardown(test_exemplar_normals, setup, teardown),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
