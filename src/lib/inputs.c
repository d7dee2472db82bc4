/* lb_exemplar and lb_normals: the painting decoded at once, the maps kept
 * as their files' bytes until a renderer decodes them by its settings'
 * conventions (include/litblit/inputs.h). */
#include "lib/lib_int.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/file.h"
#include "io/map.h"
#include "io/png.h"

/* An input file held in memory (lbl_blob, lib_int.h). */
static void
lbl_blob_free(lbl_blob *b)
{
	free(b->data);
	free(b->name);
	memset(b, 0, sizeof *b);
}

static int
lbl_blob_read(lbl_blob *b, const char *path, lb_error *err)
{
	memset(b, 0, sizeof *b);
	if (path == NULL)
		return lb_error_set(err, LB_EINVAL, NULL, "no file named (path NULL)");
	b->name = strdup(path);
	if (b->name == NULL)
		return lb_error_nomem(err, "file name");
	if (lb_file_read(path, (size_t)1 << 30, &b->data, &b->len, err) < 0) {
		lbl_blob_free(b);
		return -1;
	}
	return 0;
}

static int
lbl_blob_copy(lbl_blob *b, const void *data, size_t len, const char *name,
	      lb_error *err)
{
	memset(b, 0, sizeof *b);
	if (data == NULL || len == 0)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "%s: no data (NULL or 0 bytes)", name);
	if (len > (size_t)1 << 30)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "%s: %zu bytes, over the 1 GiB an input may have",
				    name, len);
	b->name = strdup(name);
	b->data = malloc(len);
	if (b->name == NULL || b->data == NULL) {
		lbl_blob_free(b);
		return lb_error_nomem(err, name);
	}
	memcpy(b->data, data, len);
	b->len = len;
	return 0;
}

/* An input's bytes: the file at `path` (from_file), or a copy of len
 * bytes at data named `name`. A failure's message starts with `field`
 * (NULL: none) when it does not name it already. */
static lb_status
take_blob(lbl_blob *b, int from_file, const char *path, const void *data,
	  size_t len, const char *name, const char *field, lb_report *rep)
{
	lb_error err;
	int rc;

	lb_error_clear(&err);
	rc = from_file ? lbl_blob_read(b, path, &err) :
	     lbl_blob_copy(b, data, len, name, &err);
	if (rc == 0)
		return LB_STATUS_OK;
	if (field != NULL && strncmp(err.msg, field, strlen(field)) != 0) {
		lb_error_prefix(&err, "%s: ", field);
		snprintf(err.field, sizeof err.field, "%s", field);
	}
	return lbl_fail(rep, &err);
}

static lb_exemplar *
exemplar_of(lb_image *img, const char *name, lb_report *rep)
{
	lb_exemplar *ex = calloc(1, sizeof *ex);
	lb_error err;

	if (ex == NULL || (ex->name = strdup(name)) == NULL) {
		free(ex);
		lb_image_free(img);
		lb_error_clear(&err);
		lb_error_nomem(&err, "exemplar");
		lbl_fail(rep, &err);
		return NULL;
	}
	ex->img = img;
	return ex;
}

lb_exemplar *
lb_exemplar_load(const char *path, lb_report *rep)
{
	lb_image *img;
	lb_error err;

	lb_error_clear(&err);
	if (path == NULL) {
		lbl_failf(rep, LB_EINVAL, "exemplar", "exemplar: no file named (path NULL)");
		return NULL;
	}
	img = lb_png_read_file(path, LB_MAX_INPUT_PIXELS, NULL, &err);
	if (img == NULL) {
		lbl_fail(rep, &err);
		return NULL;
	}
	return exemplar_of(img, path, rep);
}

lb_exemplar *
lb_exemplar_decode(const void *data, size_t len, lb_report *rep)
{
	lb_image *img;
	lb_error err;

	lb_error_clear(&err);
	if (data == NULL || len == 0) {
		lbl_failf(rep, LB_EINVAL, "exemplar", "exemplar: no data (NULL or 0 bytes)");
		return NULL;
	}
	img = lb_png_decode(data, len, LB_MAX_INPUT_PIXELS, NULL, &err);
	if (img == NULL) {
		lb_error_name_file(&err, "exemplar", LB_PATH_BARE);
		lbl_fail(rep, &err);
		return NULL;
	}
	return exemplar_of(img, "exemplar", rep);
}

lb_exemplar *
lb_exemplar_from_rgba(const uint8_t *rgba, int w, int h, size_t stride,
		      lb_report *rep)
{
	lb_image *img;
	lb_error err;

	lb_error_clear(&err);
	if (rgba == NULL || w < 1 || h < 1 || (size_t)w > SIZE_MAX / 4 ||
	    stride < (size_t)w * 4) {
		lbl_failf(rep, LB_EINVAL, "exemplar",
			  "exemplar: bad pixels (%s, %dx%d, stride %zu: need 1x1 or more and a stride of at least 4 x width)",
			  rgba == NULL ? "NULL" : "data", w, h, stride);
		return NULL;
	}
	if ((uint64_t)w * (uint64_t)h > LB_MAX_INPUT_PIXELS) {
		lbl_failf(rep, LB_ELIMIT, "exemplar",
			  "exemplar: %dx%d is over the limit of %u pixels",
			  w, h, LB_MAX_INPUT_PIXELS);
		return NULL;
	}
	img = lb_image_new(w, h, 4, &err);
	if (img == NULL) {
		lbl_fail(rep, &err);
		return NULL;
	}
	/* as lb_png_decode reads an 8-bit PNG: sample / 255 */
	for (int y = 0; y < h; y++) {
		const uint8_t *s = rgba + (size_t)y * stride;
		float *d = img->px + (size_t)y * (size_t)w * 4;

		for (size_t i = 0; i < (size_t)w * 4; i++)
			d[i] = (float)s[i] / 255.0f;
	}
	return exemplar_of(img, "exemplar", rep);
}

/* The exemplar's normal map is checked as a map is (a PNG or EXR header
 * within the limits), and decoded by the renderer. */
static lb_status
set_exemplar_normals(lb_exemplar *ex, lbl_blob *b, lb_report *rep)
{
	lb_error err;
	int w, h;

	lb_error_clear(&err);
	if (lb_map_probe(b->data, b->len, LB_MAX_INPUT_PIXELS, NULL, &w, &h,
			 &err) < 0) {
		lb_error_name_file(&err, b->name, LB_PATH_BARE);
		lb_error_prefix(&err, "exemplar_normals: ");
		snprintf(err.field, sizeof err.field, "exemplar_normals");
		lbl_blob_free(b);
		return lbl_fail(rep, &err);
	}
	lbl_blob_free(&ex->normals);
	ex->normals = *b;
	return LB_STATUS_OK;
}

static lb_status
exemplar_normals(lb_exemplar *ex, int from_file, const char *path,
		 const void *data, size_t len, lb_report *rep)
{
	lbl_blob b;
	lb_status st;

	if (ex == NULL)
		return lbl_failf(rep, LB_EINVAL, NULL, "exemplar: NULL");
	st = take_blob(&b, from_file, path, data, len, "exemplar_normals",
		       "exemplar_normals", rep);
	return st != LB_STATUS_OK ? st : set_exemplar_normals(ex, &b, rep);
}

lb_status
lb_exemplar_load_normals(lb_exemplar *ex, const char *path, lb_report *rep)
{
	return exemplar_normals(ex, 1, path, NULL, 0, rep);
}

lb_status
lb_exemplar_decode_normals(lb_exemplar *ex, const void *data, size_t len,
			   lb_report *rep)
{
	return exemplar_normals(ex, 0, NULL, data, len, rep);
}

int
lb_exemplar_width(const lb_exemplar *ex)
{
	return ex != NULL ? ex->img->w : 0;
}

int
lb_exemplar_height(const lb_exemplar *ex)
{
	return ex != NULL ? ex->img->h : 0;
}

void
lb_exemplar_free(lb_exemplar *ex)
{
	if (ex == NULL)
		return;
	lb_image_free(ex->img);
	free(ex->name);
	lbl_blob_free(&ex->normals);
	free(ex);
}

/* A map from its bytes: the header says its size (PNG IHDR; EXR header,
 * the layer chosen later by the settings). */
static lb_normals *
normals_of(lbl_blob *b, lb_report *rep)
{
	lb_normals *m;
	lb_error err;
	int w, h;

	lb_error_clear(&err);
	if (lb_map_probe(b->data, b->len, LB_MAX_INPUT_PIXELS, NULL, &w, &h,
			 &err) < 0) {
		lb_error_name_file(&err, b->name, LB_PATH_BARE);
		lbl_blob_free(b);
		lbl_fail(rep, &err);
		return NULL;
	}
	m = calloc(1, sizeof *m);
	if (m == NULL) {
		lbl_blob_free(b);
		lb_error_nomem(&err, "normal map");
		lbl_fail(rep, &err);
		return NULL;
	}
	m->map = *b;
	m->w = w;
	m->h = h;
	return m;
}

lb_normals *
lb_normals_load(const char *path, lb_report *rep)
{
	lbl_blob b;

	if (take_blob(&b, 1, path, NULL, 0, NULL, NULL, rep) != LB_STATUS_OK)
		return NULL;
	return normals_of(&b, rep);
}

lb_normals *
lb_normals_decode(const void *data, size_t len, lb_report *rep)
{
	lbl_blob b;

	if (take_blob(&b, 0, NULL, data, len, "normals", NULL, rep) != LB_STATUS_OK)
		return NULL;
	return normals_of(&b, rep);
}

/* A position pass must be a PNG or an OpenEXR file; its size and
 * samples are checked against the map (lb_guide_set_position) when it
 * is decoded. */
static lb_status
set_position(lb_normals *m, lbl_blob *b, lb_report *rep)
{
	if (lb_map_sniff(b->data, b->len) == LB_MAP_UNKNOWN) {
		lb_status st = lbl_failf(rep, LB_EFORMAT, "guide.position",
					 "guide.position: %s: not a PNG or OpenEXR file (unknown signature)",
					 b->name);

		lbl_blob_free(b);
		return st;
	}
	lbl_blob_free(&m->position);
	m->position = *b;
	return LB_STATUS_OK;
}

static lb_status
position(lb_normals *m, int from_file, const char *path, const void *data,
	 size_t len, lb_report *rep)
{
	lbl_blob b;
	lb_status st;

	if (m == NULL)
		return lbl_failf(rep, LB_EINVAL, NULL, "normals: NULL");
	st = take_blob(&b, from_file, path, data, len, "position",
		       "guide.position", rep);
	return st != LB_STATUS_OK ? st : set_position(m, &b, rep);
}

lb_status
lb_normals_load_position(lb_normals *m, const char *path, lb_report *rep)
{
	return position(m, 1, path, NULL, 0, rep);
}

lb_status
lb_normals_decode_position(lb_normals *m, const void *data, size_t len,
			   lb_report *rep)
{
	return position(m, 0, NULL, data, len, rep);
}

int
lb_normals_width(const lb_normals *m)
{
	return m != NULL ? m->w : 0;
}

int
lb_normals_height(const lb_normals *m)
{
	return m != NULL ? m->h : 0;
}

void
lb_normals_free(lb_normals *m)
{
	if (m == NULL)
		return;
	lbl_blob_free(&m->map);
	lbl_blob_free(&m->position);
	free(m);
}
