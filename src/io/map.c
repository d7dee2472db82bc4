/* Maps in either format: the magic number picks libpng or OpenEXRCore. */
#include "map.h"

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

static lb_guide *
decode_guide(lb_map_format f, const void *buf, size_t len,
	     uint64_t max_pixels, const lb_spec *spec, const lb_guide_conv *cv,
	     lb_error *err)
{
	if (f == LB_MAP_EXR)
		return lb_exr_decode_guide(buf, len, max_pixels, spec->layer, cv,
					   NULL, err);
	return lb_png_decode_guide(buf, len, max_pixels, cv, NULL, err);
}

lb_guide *
lb_map_decode_guide(const void *buf, size_t len, uint64_t max_pixels,
		    const lb_spec *spec, int map, lb_error *err)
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
	g = decode_guide(f, buf, len, max_pixels, spec, &cv, err);
	/* guide.alpha auto: a straight decode counts how the fringe fits each
	 * reading; a premultiplied one is decoded again, divided */
	if (g != NULL && spec->map_alpha == LB_ALPHA_AUTO && g->has_alpha &&
	    lb_inspect_alpha(&g->stats)) {
		lb_guide_free(g);
		cv.unpremultiply = 1;
		g = decode_guide(f, buf, len, max_pixels, spec, &cv, err);
	}
	if (g != NULL)
		g->stats.unpremultiplied = cv.unpremultiply;
	return g;
}

lb_guide *
lb_map_read_guide(const char *path, uint64_t max_pixels, const lb_spec *spec,
		  int map, lb_error *err)
{
	unsigned char *buf;
	size_t len;
	lb_guide *g;

	if (lb_file_read(path, FILE_MAX, &buf, &len, err) < 0)
		return NULL;
	g = lb_map_decode_guide(buf, len, max_pixels, spec, map, err);
	free(buf);
	if (g == NULL)
		lb_error_name_file(err, path, LB_PATH_BARE);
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
