/* A job's assets (sched_assets.c). */
#ifndef LBD_SCHED_ASSETS_H
#define LBD_SCHED_ASSETS_H

#include <stddef.h>

#include "core/error.h"
#include "core/guide.h"
#include "core/image.h"
#include "core/spec.h"
#include "server/conf.h"
#include "server/store/store.h"

/* "normals" for a one-map job, "normals[i]" for a sequence. */
void lbd_normals_field(char *buf, size_t cap, int n_normals, int i);

/* The path of asset id, its bytes (at most max_upload_bytes), the
 * exemplar decoded, normal map i decoded by the spec's guide conventions
 * with its position pass; err names the field and the asset id, never a
 * path. */
int lbd_asset_path(lbd_store *store, const char *field, const char *id,
		   char *path, size_t cap, lb_error *err);
int lbd_asset_bytes(lbd_store *store, const lbd_config *cfg, const char *field,
		    const char *id, unsigned char **buf, size_t *len,
		    lb_error *err);
lb_image *lbd_asset_exemplar(lbd_store *store, const lbd_config *cfg,
			     const char *id, lb_error *err);
lb_guide *lbd_asset_map(lbd_store *store, const lbd_config *cfg,
			const lb_spec *spec, int i, lb_error *err);

/* The exemplar's normal map (spec->exemplar_normals, an asset id)
 * decoded by the spec's exemplar_guide conventions
 * (lb_map_decode_exemplar_guide); err names exemplar_normals and the
 * asset id, never a path. */
lb_guide *lbd_asset_exemplar_normals(lbd_store *store, const lbd_config *cfg,
				     const lb_spec *spec, lb_error *err);

#endif
