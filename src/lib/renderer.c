/* lb_renderer: a job's plan prepared from the settings and the inputs as
 * litblit render prepares it (core/prepare.h: the exemplar's half and the
 * map's on two threads), and its frames rendered into the caller's
 * buffers; lb_write_png (include/litblit/renderer.h). */
#include "lib/lib_int.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/inspect.h"
#include "core/prepare.h"
#include "io/map.h"
#include "io/png.h"

struct lb_renderer {
	lb_spec spec;		/* the settings' with the inputs' names */
	lb_plan *plan;
	lb_image *ex;		/* the plan borrows these three */
	lb_guide *exn;
	lb_guide *map;		/* a one-map job's */
	const lb_normals **maps;
	int n_maps;
	int sequence;
	int w, h;
};

/* Name an error of a map's decode: its file, and its field when it has
 * none yet. */
static void
name_map_error(lb_error *err, const char *file, const char *field)
{
	lb_error_name_file(err, file, LB_PATH_BARE);
	if (err->field[0] == '\0' && err->field_id == 0)
		snprintf(err->field, sizeof err->field, "%s", field);
}

/* Map i as a guide, with its position pass, by the renderer's spec. */
static lb_guide *
decode_map(const lb_spec *spec, const lb_normals *m, int i, lb_error *err)
{
	char field[32];
	lb_guide *g;
	lb_image *pos;

	snprintf(field, sizeof field, "normals[%d]", i);
	g = lb_map_decode_guide(m->map.data, m->map.len, LB_MAX_INPUT_PIXELS,
				spec, i, err);
	if (g == NULL) {
		name_map_error(err, m->map.name, field);
		return NULL;
	}
	if (m->position.data == NULL)
		return g;
	pos = lb_map_decode_position(m->position.data, m->position.len,
				     LB_MAX_INPUT_PIXELS, err);
	if (pos == NULL || lb_guide_set_position(g, pos, err) < 0) {
		name_map_error(err, m->position.name, "guide.position");
		lb_guide_free(g);
		g = NULL;
	}
	lb_image_free(pos);
	return g;
}

/* lb_prepare_plan's decoders over the library's inputs. */
typedef struct prep_ctx {
	const lb_renderer *r;
	const lb_exemplar *ex;
} prep_ctx;

static lb_image *
prep_exemplar(void *vctx, lb_error *err)
{
	prep_ctx *c = vctx;

	return lb_image_dup(c->ex->img, err);
}

static lb_guide *
prep_map(void *vctx, lb_error *err)
{
	prep_ctx *c = vctx;

	return decode_map(&c->r->spec, c->r->maps[0], 0, err);
}

static lb_guide *
prep_exemplar_normals(void *vctx, lb_error *err)
{
	prep_ctx *c = vctx;
	const lbl_blob *b = &c->ex->normals;

	return lb_map_decode_exemplar_guide(b->data, b->len,
					    LB_MAX_INPUT_PIXELS, &c->r->spec,
					    err);
}

/* An error about exemplar_normals names the field and the file
 * ("exemplar_normals: FILE: is 64x64, the exemplar is 96x96"). */
static void
name_exemplar_normals_error(const lb_exemplar *ex, lb_error *err)
{
	static const char tag[] = "exemplar_normals: ";
	char rest[LB_ERROR_MSG_MAX];

	if (err->field_id != LB_FIELD_ID(exemplar_normals) &&
	    strcmp(err->field, "exemplar_normals") != 0)
		return;
	if (strncmp(err->msg, tag, sizeof tag - 1) == 0) {
		snprintf(rest, sizeof rest, "%s", err->msg + sizeof tag - 1);
		snprintf(err->msg, sizeof err->msg, "%s", rest);
	}
	lb_error_name_file(err, ex->normals.name, LB_PATH_BARE);
	lb_error_prefix(err, "%s", tag);
	snprintf(err->field, sizeof err->field, "exemplar_normals");
	err->field_id = 0;
}

/* What core/inspect.h and the conventions' check find wrong with map i
 * (decoded into g), as warnings naming its file. */
static void
warn_map(lb_report *rep, const lb_spec *spec, const lb_normals *m,
	 const lb_guide *g)
{
	char text[LB_INSPECT_WARNINGS_MAX];

	if (lb_inspect_map_warnings(g, text, sizeof text) > 0)
		lbl_warn_lines(rep, m->map.name, text);
	if (lb_guide_warning(lb_guide_conventions(g), spec, text, sizeof text) > 0)
		lbl_warn_lines(rep, m->map.name, text);
}

/* The renderer's spec: the settings', the inputs named, a sequence's
 * frames its maps. */
static int
make_spec(lb_renderer *r, const lb_settings *s, const lb_exemplar *ex,
	  lb_error *err)
{
	lb_spec *spec = &r->spec;
	int n_pos = 0;

	if (lbl_spec_copy(spec, &s->spec, err) < 0)
		return -1;
	spec->exemplar = strdup(ex->name);
	spec->normals = calloc((size_t)r->n_maps, sizeof *spec->normals);
	if (spec->exemplar == NULL || spec->normals == NULL)
		return lb_error_nomem(err, "renderer");
	spec->n_normals = r->n_maps;
	for (int i = 0; i < r->n_maps; i++) {
		spec->normals[i] = strdup(r->maps[i]->map.name);
		if (spec->normals[i] == NULL)
			return lb_error_nomem(err, "renderer");
		n_pos += r->maps[i]->position.data != NULL;
	}
	if (n_pos > 0 && n_pos < r->n_maps) {
		for (int i = 0; i < r->n_maps; i++)
			if (r->maps[i]->position.data == NULL)
				return lb_error_set(err, LB_EINVAL, "guide.position",
						    "guide.position: map %d (%s) has no position pass, while %d of the %d maps have one: give every map one, or none",
						    i, r->maps[i]->map.name, n_pos, r->n_maps);
	}
	if (n_pos > 0) {
		spec->position = calloc((size_t)r->n_maps, sizeof *spec->position);
		if (spec->position == NULL)
			return lb_error_nomem(err, "renderer");
		spec->n_position = r->n_maps;
		for (int i = 0; i < r->n_maps; i++)
			if ((spec->position[i] = strdup(r->maps[i]->position.name)) == NULL)
				return lb_error_nomem(err, "renderer");
	}
	if (ex->normals.data != NULL &&
	    (spec->exemplar_normals = strdup(ex->normals.name)) == NULL)
		return lb_error_nomem(err, "renderer");
	if (r->n_maps > 1 && !s->frames_set)
		spec->frames = r->n_maps;
	return lb_spec_check(spec, err);
}

/* A sequence's maps share one size (their headers). */
static int
check_sizes(const lb_renderer *r, lb_error *err)
{
	const lb_normals *m0 = r->maps[0];

	for (int i = 1; i < r->n_maps; i++) {
		const lb_normals *m = r->maps[i];
		char field[32];

		if (m->w == m0->w && m->h == m0->h)
			continue;
		snprintf(field, sizeof field, "normals[%d]", i);
		return lb_error_set(err, LB_EINVAL, field,
				    "normals[%d]: %s is %dx%d, but normals[0] (%s) is %dx%d: the maps of a sequence must share one size",
				    i, m->map.name, m->w, m->h, m0->map.name,
				    m0->w, m0->h);
	}
	return 0;
}

/* Prepare the plan; 0, or -1 with err. */
static int
prepare(lb_renderer *r, const lb_exemplar *ex, lb_report *rep, lb_error *err)
{
	prep_ctx c = { r, ex };
	lb_prepare_inputs in = {
		.ctx = &c, .exemplar = prep_exemplar, .map = prep_map,
		.exemplar_normals = ex->normals.data != NULL ?
				    prep_exemplar_normals : NULL
	};
	lb_prepared prep;
	char text[LB_INSPECT_WARNINGS_MAX];
	lb_guide *map0 = NULL;
	int rc = -1;

	memset(&prep, 0, sizeof prep);
	r->plan = lb_plan_alloc(&r->spec, err);
	if (r->plan == NULL)
		return -1;
	(void)lb_prepare_plan(r->plan, 2, &in, &prep);
	r->ex = prep.ex;
	r->exn = prep.exn;
	r->map = prep.map;
	/* the warnings first, then the errors in the command's order:
	 * exemplar, exemplar normals, map, the preparation's */
	if (prep.ex != NULL && ex->normals.data == NULL &&
	    lb_inspect_exemplar_warnings(prep.ex, text, sizeof text) > 0)
		lbl_warn_lines(rep, ex->name, text);
	if (prep.exn != NULL &&
	    lb_map_exemplar_warnings(prep.exn, &r->spec, text, sizeof text) > 0) {
		char name[LB_ERROR_MSG_MAX];

		snprintf(name, sizeof name, "exemplar_normals: %s",
			 ex->normals.name);
		lbl_warn_lines(rep, name, text);
	}
	if (prep.map != NULL)
		warn_map(rep, &r->spec, r->maps[0], prep.map);
	if (prep.ex == NULL) {
		*err = prep.ex_err;
		return -1;
	}
	if (ex->normals.data != NULL && prep.ex_rc < 0 &&
	    (prep.exn == NULL ||
	     prep.ex_err.field_id == LB_FIELD_ID(exemplar_normals))) {
		*err = prep.ex_err;
		name_exemplar_normals_error(ex, err);
		return -1;
	}
	if (r->sequence) {
		if (check_sizes(r, err) < 0)
			return -1;
		/* map 0 stands for the sequence's warnings, and its
		 * position pass gives the surface clustering its box */
		map0 = decode_map(&r->spec, r->maps[0], 0, err);
		if (map0 == NULL)
			return -1;
		warn_map(rep, &r->spec, r->maps[0], map0);
		if (r->spec.n_position > 0 &&
		    lb_plan_set_surface(r->plan, map0, err) < 0)
			goto out;
	} else if (prep.map == NULL) {
		*err = prep.map_err;
		return -1;
	}
	if (prep.ex_rc < 0) {
		*err = prep.ex_err;
		goto out;
	}
	if (prep.map_rc < 0) {
		*err = prep.map_err;
		goto out;
	}
	if (ex->normals.data != NULL &&
	    lb_plan_coverage_warning(r->plan, r->sequence ? map0 : r->map,
				     "frame 0", text, sizeof text))
		lbl_warn_lines(rep, "exemplar_normals", text);
	rc = 0;
out:
	lb_guide_free(map0);
	return rc;
}

lb_renderer *
lb_renderer_new(const lb_settings *s, const lb_exemplar *ex,
		const lb_normals *const *maps, size_t n_maps, lb_report *rep)
{
	lb_renderer *r;
	lb_error err;

	lb_error_clear(&err);
	if (s == NULL || ex == NULL) {
		lbl_failf(rep, LB_EINVAL, NULL, "renderer: %s is NULL",
			  s == NULL ? "settings" : "exemplar");
		return NULL;
	}
	if (maps == NULL || n_maps < 1 || n_maps > LB_MAX_NORMALS) {
		lbl_failf(rep, LB_EINVAL, "normals",
			  "normals: give 1 to %d normal maps, not %zu",
			  LB_MAX_NORMALS, maps == NULL ? (size_t)0 : n_maps);
		return NULL;
	}
	for (size_t i = 0; i < n_maps; i++)
		if (maps[i] == NULL) {
			char field[32];

			snprintf(field, sizeof field, "normals[%zu]", i);
			lbl_failf(rep, LB_EINVAL, field, "%s: NULL", field);
			return NULL;
		}
	r = calloc(1, sizeof *r);
	if (r == NULL ||
	    (r->maps = malloc(n_maps * sizeof *r->maps)) == NULL) {
		free(r);
		lb_error_nomem(&err, "renderer");
		lbl_fail(rep, &err);
		return NULL;
	}
	lb_spec_init(&r->spec);
	memcpy(r->maps, maps, n_maps * sizeof *r->maps);
	r->n_maps = (int)n_maps;
	r->sequence = n_maps > 1;
	r->w = maps[0]->w;
	r->h = maps[0]->h;
	if (make_spec(r, s, ex, &err) < 0 || prepare(r, ex, rep, &err) < 0) {
		lbl_fail(rep, &err);
		lb_renderer_free(r);
		return NULL;
	}
	if (!r->sequence) {
		r->w = r->map->w;
		r->h = r->map->h;
	}
	return r;
}

int
lb_renderer_frames(const lb_renderer *r)
{
	return r != NULL ? r->spec.frames : 0;
}

int
lb_renderer_width(const lb_renderer *r)
{
	return r != NULL ? r->w : 0;
}

int
lb_renderer_height(const lb_renderer *r)
{
	return r != NULL ? r->h : 0;
}

void
lb_renderer_free(lb_renderer *r)
{
	if (r == NULL)
		return;
	lb_plan_free(r->plan);
	lb_guide_free(r->map);
	lb_guide_free(r->exn);
	lb_image_free(r->ex);
	lb_spec_free(&r->spec);
	free(r->maps);
	free(r);
}

static inline unsigned
sample(const lb_raster *src, const unsigned char *row, int x, int c)
{
	if (src->depth == 16)
		return ((const uint16_t *)row)[x * src->channels + c];
	return row[x * src->channels + c];
}

/* src (1..4 channels, 8 or 16 bits) into dst as RGBA of `depth` bits. */
static void
copy_rgba(const lb_raster *src, void *dst, size_t stride, int depth)
{
	unsigned max = src->depth == 16 ? 65535u : 255u;

	for (int y = 0; y < src->h; y++) {
		const unsigned char *row = src->data + (size_t)y * src->stride;
		unsigned char *d8 = (unsigned char *)dst + (size_t)y * stride;
		uint16_t *d16 = (uint16_t *)(void *)d8;

		for (int x = 0; x < src->w; x++) {
			unsigned v[4];

			switch (src->channels) {
			case 1:
			case 2:
				v[0] = v[1] = v[2] = sample(src, row, x, 0);
				v[3] = src->channels == 2 ?
				       sample(src, row, x, 1) : max;
				break;
			default:
				for (int c = 0; c < 3; c++)
					v[c] = sample(src, row, x, c);
				v[3] = src->channels == 4 ?
				       sample(src, row, x, 3) : max;
			}
			for (int c = 0; c < 4; c++) {
				unsigned o = v[c];

				if (src->depth == 16 && depth == 8)
					o = (o * 255u + 32767u) / 65535u;
				else if (src->depth == 8 && depth == 16)
					o *= 257u;
				if (depth == 16)
					d16[x * 4 + c] = (uint16_t)o;
				else
					d8[x * 4 + c] = (unsigned char)o;
			}
		}
	}
}

lb_status
lb_renderer_render_layer(const lb_renderer *r, int frame, const char *layer,
			 void *rgba, size_t stride, int depth, lb_report *rep)
{
	lb_guide *map = NULL;
	lb_frame fr;
	lb_error err;
	lb_layer l;
	lb_status st;

	lb_error_clear(&err);
	if (r == NULL || rgba == NULL)
		return lbl_failf(rep, LB_EINVAL, NULL, "render: %s is NULL",
				 r == NULL ? "the renderer" : "the buffer");
	if (depth != 8 && depth != 16)
		return lbl_failf(rep, LB_EINVAL, NULL,
				 "render: depth must be 8 or 16, not %d", depth);
	if (stride / (size_t)(depth / 2) < (size_t)r->w)
		return lbl_failf(rep, LB_EINVAL, NULL,
				 "render: a stride of %zu bytes is less than a row of %d RGBA pixels at %d bits (%zu bytes)",
				 stride, r->w, depth, (size_t)r->w * (size_t)(depth / 2));
	if (frame < 0 || frame >= r->spec.frames)
		return lbl_failf(rep, LB_EINVAL, "frames",
				 "render: frame %d is not one of the job's frames 0..%d",
				 frame, r->spec.frames - 1);
	if (layer == NULL || lb_layer_parse(layer, &l) < 0)
		return lbl_failf(rep, LB_EINVAL, "layers",
				 "render: '%s' is not a layer (final, base, detail, clusters, labels, guidance)",
				 layer != NULL ? layer : "(NULL)");
	if (!(r->spec.layers & LB_LAYER_BIT(l)))
		return lbl_failf(rep, LB_EINVAL, "layers",
				 "render: the settings' layers do not hold '%s': add it to \"layers\"",
				 layer);
	if (r->sequence) {
		map = decode_map(&r->spec, r->maps[frame], frame, &err);
		if (map == NULL)
			return lbl_fail(rep, &err);
	}
	memset(&fr, 0, sizeof fr);
	if (lb_plan_render(r->plan, frame, map, &fr, &err) < 0) {
		st = lbl_fail(rep, &err);
	} else if (fr.layer[l] == NULL) {
		st = lbl_failf(rep, LB_EINTERNAL, NULL,
			       "render: the renderer produced no '%s' layer",
			       layer);
	} else {
		copy_rgba(fr.layer[l], rgba, stride, depth);
		st = LB_STATUS_OK;
	}
	lb_frame_release(&fr);
	lb_guide_free(map);
	return st;
}

lb_status
lb_renderer_render(const lb_renderer *r, int frame, uint8_t *rgba,
		   size_t stride, lb_report *rep)
{
	return lb_renderer_render_layer(r, frame, "final", rgba, stride, 8, rep);
}

lb_status
lb_write_png(const char *path, const void *rgba, int w, int h, size_t stride,
	     int depth, int level, lb_report *rep)
{
	lb_raster view;
	lb_error err;

	lb_error_clear(&err);
	if (path == NULL || rgba == NULL)
		return lbl_failf(rep, LB_EINVAL, NULL, "PNG: %s is NULL",
				 path == NULL ? "the path" : "the buffer");
	if (w < 1 || h < 1 || w > LB_IMAGE_MAX_SIDE || h > LB_IMAGE_MAX_SIDE ||
	    (depth != 8 && depth != 16) || level < 0 || level > 9 ||
	    stride / (size_t)(depth / 2) < (size_t)w)
		return lbl_failf(rep, LB_EINVAL, NULL,
				 "%s: bad PNG parameters (%dx%d, depth %d, level %d, stride %zu: need 1..%d pixels a side, depth 8 or 16, level 0..9, a stride of at least a row)",
				 path, w, h, depth, level, stride,
				 LB_IMAGE_MAX_SIDE);
	view.w = w;
	view.h = h;
	view.channels = 4;
	view.depth = depth;
	view.stride = stride;
	view.data = (unsigned char *)rgba;	/* only read */
	if (lb_png_write_file(path, &view, level, &err) < 0)
		return lbl_fail(rep, &err);
	return LB_STATUS_OK;
}
