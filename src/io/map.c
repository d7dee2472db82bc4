/* Maps in either format: the magic number picks libpng or OpenEXRCore. */
#include "map.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/inspect.h"
#include "io/exr.h"
#include "io/file.h"
#include "io/png.h"

#define FILE_MAX ((size_t)1 << 30)

lb_map_format
lb_map_sniff(const void *buf, size_t len)
{
	static const unsigned char png[8] = { 0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n' };

	if (lb_exr_is(buf, len))
		return LB_MAP_EXR;
	if (buf != NULL && len >= sizeof png && memcmp(buf, png, sizeof png) == 0)
		return LB_MAP_PNG;
	return LB_MAP_UNKNOWN;
}

const char *
lb_map_mime(lb_map_format f)
{
	switch (f) {
	case LB_MAP_PNG:
		return "image/png";
	case LB_MAP_EXR:
		return "image/x-exr";
	case LB_MAP_UNKNOWN:
		break;
	}
	return NULL;
}

static int
unknown(lb_error *err)
{
	return lb_error_set(err, LB_EFORMAT, NULL,
			    "not a PNG or OpenEXR file (unknown signature)");
}

int
lb_map_probe(const void *buf, size_t len, uint64_t max_pixels,
	     const char *layer, int *w, int *h, lb_error *err)
{
	lb_png_info pi;
	lb_exr_info ei;

	switch (lb_map_sniff(buf, len)) {
	case LB_MAP_EXR:
		if (lb_exr_probe(buf, len, max_pixels, layer, &ei, err) != 0)
			return -1;
		*w = ei.w;
		*h = ei.h;
		return 0;
	case LB_MAP_PNG:
		if (lb_png_probe(buf, len, max_pixels, &pi, err) != 0)
			return -1;
		*w = pi.w;
		*h = pi.h;
		return 0;
	case LB_MAP_UNKNOWN:
		break;
	}
	return unknown(err);
}

/* lb_map_probe of the first `cap` bytes of path (all of it when cap is
 * 0): 0; -1 with err, which names the path; or 1 when an EXR's probe
 * failed on `cap` bytes that may be less than the file (its header may be
 * longer). */
static int
probe_file(const char *path, size_t cap, const char *layer,
	   uint64_t max_pixels, int *w, int *h, lb_error *err)
{
	unsigned char *buf = NULL;
	size_t len;
	int rc;

	if (cap == 0) {
		if (lb_file_read(path, FILE_MAX, &buf, &len, err) < 0)
			return -1;
	} else {
		if ((buf = malloc(cap)) == NULL)
			return lb_error_nomem(err, path);
		if (lb_file_read_head(path, buf, cap, &len, err) < 0) {
			free(buf);
			return -1;
		}
	}
	rc = lb_map_probe(buf, len, max_pixels, layer, w, h, err);
	if (rc != 0 && cap > 0 && len == cap &&
	    lb_map_sniff(buf, len) == LB_MAP_EXR)
		rc = 1;
	else if (rc != 0)
		lb_error_name_file(err, path, LB_PATH_BARE);
	free(buf);
	return rc;
}

int
lb_map_file_info(const char *path, const lb_spec *spec, uint64_t max_pixels,
		 int *w, int *h, lb_error *err)
{
	/* a PNG's header is in its first 33 bytes; an EXR's has no fixed
	 * length but is small: its first MiB, then the whole file */
	static const size_t caps[] = { 64, (size_t)1 << 20, 0 };
	const char *layer = spec != NULL ? spec->layer : NULL;
	int rc = 1;

	for (size_t i = 0; rc == 1 && i < sizeof caps / sizeof caps[0]; i++)
		rc = probe_file(path, caps[i], layer, max_pixels, w, h, err);
	return rc;
}

/* An EXR on `threads` threads (its chunks shared out; the same guide at
 * any count); a PNG is one zlib stream, decoded on the caller's. */
static lb_guide *
decode_guide(lb_map_format f, const void *buf, size_t len,
	     uint64_t max_pixels, const lb_spec *spec, const lb_guide_conv *cv,
	     int threads, lb_error *err)
{
	if (f == LB_MAP_EXR)
		return lb_exr_decode_guide_threads(buf, len, max_pixels,
						   spec->layer, cv, threads,
						   NULL, err);
	return lb_png_decode_guide(buf, len, max_pixels, cv, NULL, err);
}

lb_guide *
lb_map_decode_guide(const void *buf, size_t len, uint64_t max_pixels,
		    const lb_spec *spec, int map, lb_error *err)
{
	return lb_map_decode_guide_threads(buf, len, max_pixels, spec, map, 1,
					   err);
}

lb_guide *
lb_map_decode_guide_threads(const void *buf, size_t len, uint64_t max_pixels,
			    const lb_spec *spec, int map, int threads,
			    lb_error *err)
{
	lb_map_format f = lb_map_sniff(buf, len);
	lb_guide_conv cv;
	lb_guide *g;

	if (f == LB_MAP_UNKNOWN) {
		unknown(err);
		return NULL;
	}
	if (lb_guide_conv_for(spec, map, f == LB_MAP_EXR, &cv, err) != 0)
		return NULL;
	g = decode_guide(f, buf, len, max_pixels, spec, &cv, threads, err);
	/* guide.alpha auto: a straight decode counts how the fringe fits each
	 * reading; a premultiplied one is decoded again, divided */
	if (g != NULL && spec->map_alpha == LB_ALPHA_AUTO && g->has_alpha &&
	    lb_inspect_alpha(&g->stats)) {
		lb_guide_free(g);
		cv.unpremultiply = 1;
		g = decode_guide(f, buf, len, max_pixels, spec, &cv, threads, err);
	}
	if (g != NULL)
		g->stats.unpremultiplied = cv.unpremultiply;
	return g;
}

lb_guide *
lb_map_read_guide(const char *path, uint64_t max_pixels, const lb_spec *spec,
		  int map, lb_error *err)
{
	return lb_map_read_guide_threads(path, max_pixels, spec, map, 1, err);
}

lb_guide *
lb_map_read_guide_threads(const char *path, uint64_t max_pixels,
			  const lb_spec *spec, int map, int threads,
			  lb_error *err)
{
	unsigned char *buf;
	size_t len;
	lb_guide *g;

	if (lb_file_read(path, FILE_MAX, &buf, &len, err) < 0)
		return NULL;
	g = lb_map_decode_guide_threads(buf, len, max_pixels, spec, map,
					threads, err);
	free(buf);
	if (g == NULL)
		lb_error_name_file(err, path, LB_PATH_BARE);
	return g;
}

/* The spec that reads the exemplar's normal map: the job's, its guide
 * conventions replaced by exemplar_guide's (orthographic: the exemplar
 * is a picture, not a view with a field of view). A shallow copy: it
 * owns nothing and is not freed. */
static void
exemplar_view(const lb_spec *spec, lb_spec *ex)
{
	*ex = *spec;
	ex->space = spec->ex_space;
	ex->flip_y = spec->ex_flip_y;
	ex->flip_z = spec->ex_flip_z;
	ex->encoding = spec->ex_encoding;
	ex->map_alpha = spec->ex_map_alpha;
	ex->projection = LB_PROJECTION_ORTHOGRAPHIC;
	ex->fov = 0;
	ex->camera = spec->ex_camera;
	ex->n_camera = spec->n_ex_camera;
	memcpy(ex->layer, spec->ex_layer, sizeof ex->layer);
}

/* `in` into out[cap] with the guide keys it names as exemplar_guide's
 * ("guide.layer" -> "exemplar_guide.layer"; one already so stays). */
static void
exemplar_keys(const char *in, char *out, size_t cap)
{
	size_t used = 0;
	const char *s = in;

	out[0] = '\0';
	while (*s != '\0' && used + 1 < cap) {
		const char *hit = strstr(s, "guide.");
		size_t n = hit != NULL ? (size_t)(hit - s) : strlen(s);
		int own = hit != NULL && hit > in && hit[-1] == '_';
		int r;

		if (hit == NULL)
			r = snprintf(out + used, cap - used, "%s", s);
		else
			r = snprintf(out + used, cap - used, "%.*s%sguide.",
				     (int)n, s, own ? "" : "exemplar_");
		if (r < 0)
			break;
		used += (size_t)r < cap - used ? (size_t)r : cap - used - 1;
		s = hit != NULL ? hit + 6 : s + n;
	}
}

/* An error of the decode, about the exemplar's normal map: field
 * exemplar_normals, "exemplar_normals: " + the message (`path`, when not
 * NULL, named first), the guide keys it names as exemplar_guide's. */
static void
exemplar_error(lb_error *err, const char *path)
{
	char msg[LB_ERROR_MSG_MAX];

	if (err == NULL)
		return;
	exemplar_keys(err->msg, msg, sizeof msg);
	if (path != NULL)
		lb_error_set(err, err->code, "exemplar_normals",
			     "exemplar_normals: %s: %s", path, msg);
	else
		lb_error_set(err, err->code, "exemplar_normals",
			     "exemplar_normals: %s", msg);
	err->field_id = LB_FIELD_ID(exemplar_normals);
}

/* The exemplar's map decoded, and refused when its vectors are no
 * normals (core/inspect.h's finding, which for a frame's map is a
 * warning: the painting would be looked up by noise). */
static lb_guide *
decode_exemplar(const void *buf, size_t len, uint64_t max_pixels,
		const lb_spec *spec, lb_error *err)
{
	char text[LB_INSPECT_WARNINGS_MAX];
	lb_spec ex;
	lb_guide *g;

	exemplar_view(spec, &ex);
	g = lb_map_decode_guide(buf, len, max_pixels, &ex, 0, err);
	if (g != NULL && lb_inspect_map_warnings(g, text, sizeof text) > 0) {
		char *nl = strchr(text, '\n');

		if (nl != NULL)
			*nl = '\0';
		lb_error_set(err, LB_EFORMAT, NULL, "%s", text);
		lb_guide_free(g);
		g = NULL;
	}
	return g;
}

int
lb_map_exemplar_warnings(const lb_guide *g, const lb_spec *spec, char *buf,
			 size_t size)
{
	char text[2 * LB_GUIDE_WARNING_MAX];
	lb_spec ex;
	int n;

	if (size == 0)
		return 0;
	buf[0] = '\0';
	exemplar_view(spec, &ex);
	n = lb_guide_warning(lb_guide_conventions(g), &ex, text, sizeof text);
	if (n > 0)
		exemplar_keys(text, buf, size);
	return n;
}

lb_guide *
lb_map_decode_exemplar_guide(const void *buf, size_t len, uint64_t max_pixels,
			     const lb_spec *spec, lb_error *err)
{
	lb_guide *g = decode_exemplar(buf, len, max_pixels, spec, err);

	if (g == NULL)
		exemplar_error(err, NULL);
	return g;
}

lb_guide *
lb_map_read_exemplar_guide(const char *path, uint64_t max_pixels,
			   const lb_spec *spec, lb_error *err)
{
	unsigned char *buf;
	size_t len;
	lb_guide *g;

	if (lb_file_read(path, FILE_MAX, &buf, &len, err) < 0) {
		/* lb_file_read named the path */
		exemplar_error(err, NULL);
		return NULL;
	}
	g = decode_exemplar(buf, len, max_pixels, spec, err);
	free(buf);
	if (g == NULL)
		exemplar_error(err, path);
	return g;
}

lb_image *
lb_map_decode_position(const void *buf, size_t len, uint64_t max_pixels,
		       lb_error *err)
{
	static const char *const layers[] = { "Position", "P", NULL };
	lb_image *img = NULL;

	switch (lb_map_sniff(buf, len)) {
	case LB_MAP_EXR:
		for (size_t i = 0; i < sizeof layers / sizeof layers[0]; i++) {
			img = lb_exr_decode(buf, len, max_pixels, layers[i], NULL, err);
			/* only a missing layer sends us to the next name */
			if (img != NULL || err == NULL || err->code != LB_EFORMAT ||
			    strcmp(err->field, "guide.layer") != 0)
				break;
		}
		return img;
	case LB_MAP_PNG:
		return lb_png_decode(buf, len, max_pixels, NULL, err);
	case LB_MAP_UNKNOWN:
		break;
	}
	unknown(err);
	return NULL;
}

lb_image *
lb_map_read_position(const char *path, uint64_t max_pixels, lb_error *err)
{
	unsigned char *buf;
	size_t len;
	lb_image *img;

	if (lb_file_read(path, FILE_MAX, &buf, &len, err) < 0)
		return NULL;
	img = lb_map_decode_position(buf, len, max_pixels, err);
	free(buf);
	if (img == NULL)
		lb_error_name_file(err, path, LB_PATH_BARE);
	return img;
}

int
lb_map_verify(const void *buf, size_t len, uint64_t max_pixels,
	      lb_map_format *format, lb_error *err)
{
	lb_map_format f = lb_map_sniff(buf, len);

	if (format != NULL)
		*format = f;
	switch (f) {
	case LB_MAP_EXR:
		return lb_exr_verify(buf, len, max_pixels, NULL, err);
	case LB_MAP_PNG:
		return lb_png_verify(buf, len, max_pixels, NULL, err);
	case LB_MAP_UNKNOWN:
		break;
	}
	return unknown(err);
}
