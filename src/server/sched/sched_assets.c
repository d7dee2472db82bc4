/* The job assets a worker or a preview reads: an asset's bytes, the
 * exemplar, a normal map and the exemplar's normal map decoded, with messages that name the job
 * field and the asset id, never the state dir's paths (clients see
 * them). */
#include "server/sched/sched_assets.h"

#include <limits.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <nettle/sha2.h>

#include "io/file.h"
#include "io/map.h"
#include "io/png.h"

#define EXN_PREFIX "exemplar_normals: "

/* "normals" for a one-map job, "normals[i]" for a sequence. */
void
lbd_normals_field(char *buf, size_t cap, int n_normals, int i)
{
	if (n_normals > 1)
		snprintf(buf, cap, "normals[%d]", i);
	else
		snprintf(buf, cap, "normals");
}

/* Prefix err's message with "field: " and make it the error's field. */
static int
field_error(lb_error *err, const char *field)
{
	char msg[LB_ERROR_MSG_MAX];

	if (err == NULL)
		return -1;
	snprintf(msg, sizeof msg, "%s", err->msg);
	return lb_error_set(err, err->code, field, "%s: %s", field, msg);
}

int
lbd_asset_path(lbd_store *store, const char *field, const char *id,
	       char *path, size_t cap, lb_error *err)
{
	if (lbd_store_asset_path(store, id, path, cap, err) < 0)
		return field_error(err, field);
	return 0;
}

int
lbd_asset_bytes(lbd_store *store, const lbd_config *cfg, const char *field,
		const char *id, unsigned char **buf, size_t *len, lb_error *err)
{
	char path[PATH_MAX];

	if (lbd_asset_path(store, field, id, path, sizeof path, err) < 0)
		return -1;
	if (lb_file_read(path, cfg->max_upload_bytes, buf, len, err) < 0) {
		lb_error_set(err, err->code, field, err->code == LB_ENOMEM ?
			     "%s: asset %s: out of memory" :
			     "%s: asset %s cannot be read", field, id);
		return -1;
	}
	return 0;
}

lb_image *
lbd_asset_exemplar(lbd_store *store, const lbd_config *cfg, const char *id,
		   lb_error *err)
{
	unsigned char *buf;
	size_t len;
	lb_image *ex;

	if (lbd_asset_bytes(store, cfg, "exemplar", id, &buf, &len, err) < 0)
		return NULL;
	ex = lb_png_decode(buf, len, cfg->max_pixels, NULL, err);
	free(buf);
	if (ex == NULL)
		field_error(err, "exemplar");
	return ex;
}

lb_guide *
lbd_asset_map(lbd_store *store, const lbd_config *cfg, const lb_spec *spec,
	      int i, lb_error *err)
{
	return lbd_asset_map_threads(store, cfg, spec, i, 1, err);
}

lb_guide *
lbd_asset_map_threads(lbd_store *store, const lbd_config *cfg,
		      const lb_spec *spec, int i, int threads, lb_error *err)
{
	char field[32];
	unsigned char *buf;
	size_t len;
	lb_image *pos;
	lb_guide *g;

	lbd_normals_field(field, sizeof field, spec->n_normals, i);
	if (lbd_asset_bytes(store, cfg, field, spec->normals[i], &buf, &len,
			    err) < 0)
		return NULL;
	g = lb_map_decode_guide_threads(buf, len, cfg->max_pixels, spec, i,
					threads, err);
	free(buf);
	if (g == NULL) {
		field_error(err, field);
		return NULL;
	}
	if (i < spec->n_position) {
		snprintf(field, sizeof field, "guide.position[%d]", i);
		if (lbd_asset_bytes(store, cfg, field, spec->position[i], &buf,
				    &len, err) < 0) {
			lb_guide_free(g);
			return NULL;
		}
		pos = lb_map_decode_position(buf, len, cfg->max_pixels, err);
		free(buf);
		if (pos == NULL || lb_guide_set_position(g, pos, err) < 0) {
			if (pos == NULL)
				field_error(err, field);
			lb_guide_free(g);
			g = NULL;
		}
		lb_image_free(pos);
	}
	return g;
}

lb_guide *
lbd_asset_exemplar_normals(lbd_store *store, const lbd_config *cfg,
			   const lb_spec *spec, lb_error *err)
{
	unsigned char *buf;
	size_t len;
	lb_guide *g;

	if (lbd_asset_bytes(store, cfg, "exemplar_normals",
			    spec->exemplar_normals, &buf, &len, err) < 0)
		return NULL;
	g = lb_map_decode_exemplar_guide(buf, len, cfg->max_pixels, spec, err);
	free(buf);
	if (g == NULL)
		lbd_exn_name_asset(err, spec->exemplar_normals);
	return g;
}

void
lbd_exn_name_asset(lb_error *err, const char *id)
{
	char msg[LB_ERROR_MSG_MAX];

	/* "exemplar_normals: ...": the asset named after the field, as a
	 * file is after it in the CLI's */
	if (err == NULL || strncmp(err->msg, EXN_PREFIX, strlen(EXN_PREFIX)) != 0)
		return;
	snprintf(msg, sizeof msg, "%s", err->msg + strlen(EXN_PREFIX));
	lb_error_set(err, err->code, "exemplar_normals",
		     "exemplar_normals: asset %s: %s", id, msg);
}

int
lbd_exn_verdict(int rc, const lb_error *err)
{
	if (rc == 0)
		return 1;
	return err->code == LB_EFORMAT || err->code == LB_EINVAL ||
	       err->code == LB_ELIMIT;
}

/* The settings' bytes, in a fixed order, into the hash. */
static void
key_int(struct sha256_ctx *c, int v)
{
	uint8_t b[4] = { (uint8_t)(v >> 24), (uint8_t)(v >> 16),
			 (uint8_t)(v >> 8), (uint8_t)v };

	sha256_update(c, sizeof b, b);
}

void
lbd_exn_memo_key(const lb_spec *spec, const char *id,
		 unsigned char key[LBD_EXN_KEY_LEN])
{
	struct sha256_ctx c;

	sha256_init(&c);
	sha256_update(&c, strlen(id) + 1, (const uint8_t *)id);
	key_int(&c, spec->ex_space);
	key_int(&c, spec->ex_flip_y);
	key_int(&c, spec->ex_flip_z);
	key_int(&c, spec->ex_encoding);
	key_int(&c, spec->ex_map_alpha);
	sha256_update(&c, strnlen(spec->ex_layer, sizeof spec->ex_layer) + 1,
		      (const uint8_t *)spec->ex_layer);
	key_int(&c, spec->n_ex_camera);
	for (int i = 0; i < spec->n_ex_camera && spec->ex_camera != NULL; i++)
		for (int j = 0; j < 16; j++) {
			char t[40];
			int n = snprintf(t, sizeof t, "%a;", spec->ex_camera[i][j]);

			if (n > 0 && (size_t)n < sizeof t)
				sha256_update(&c, (size_t)n, (const uint8_t *)t);
		}
	sha256_digest(&c, LBD_EXN_KEY_LEN, key);
}

void
lbd_exn_layer_error(lb_error *err)
{
	static const char key[] = "guide.layer";
	char msg[LB_ERROR_MSG_MAX];
	size_t used = 0;
	const char *s;

	if (err == NULL || strcmp(err->field, key) != 0)
		return;
	msg[0] = '\0';
	for (s = err->msg; *s != '\0' && used + 1 < sizeof msg;) {
		const char *hit = strstr(s, key);
		size_t n = hit != NULL ? (size_t)(hit - s) : strlen(s);
		int r = snprintf(msg + used, sizeof msg - used, "%.*s%s", (int)n,
				 s, hit != NULL ? "exemplar_guide.layer" : "");

		if (r < 0)
			break;
		used += (size_t)r < sizeof msg - used ? (size_t)r :
			sizeof msg - used - 1;
		s = hit != NULL ? hit + strlen(key) : s + n;
	}
	lb_error_set(err, err->code, "exemplar_guide.layer", "%s", msg);
}
