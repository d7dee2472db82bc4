/* A job's assets (sched_assets.c). */
#ifndef LBD_SCHED_ASSETS_H
#define LBD_SCHED_ASSETS_H

#include <stddef.h>

#include "core/error.h"
#include "core/guide.h"
#include "core/image.h"
#include "core/spec.h"
#include "server/conf.h"
#include "server/sched/sched.h"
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
/* lbd_asset_map with an EXR's chunks on up to `threads` threads (the
 * same guide and errors at any count). */
lb_guide *lbd_asset_map_threads(lbd_store *store, const lbd_config *cfg,
				const lb_spec *spec, int i, int threads,
				lb_error *err);

/* An error of a reader that knows only the frames' guide (an EXR probe
 * without the layer) about the exemplar's normal map: its "guide.layer"
 * named as the key that sets it there, exemplar_guide.layer (the field,
 * and in the message), as io/map.h's exemplar decode names it. */
void lbd_exn_layer_error(lb_error *err);

/* The exemplar's normal map (spec->exemplar_normals, an asset id)
 * decoded by the spec's exemplar_guide conventions
 * (lb_map_decode_exemplar_guide); err names exemplar_normals and the
 * asset id, never a path. */
lb_guide *lbd_asset_exemplar_normals(lbd_store *store, const lbd_config *cfg,
				     const lb_spec *spec, lb_error *err);

/* An error of the exemplar's decode (lb_map_decode_exemplar_guide's,
 * "exemplar_normals: ...") naming asset id after the field:
 * "exemplar_normals: asset ID: ...". Other errors are left as they are. */
void lbd_exn_name_asset(lb_error *err, const char *id);

/* sched_check.c: the checks of spec's exemplar_normals asset that read
 * its header (present; read as its decode would, its exemplar_guide.layer
 * there; not a gray PNG; the exemplar's size), as lbd_sched_submit makes
 * them: the cheap ones, before its content is decoded. 0 (also without
 * exemplar_normals), or -1 with err naming exemplar_normals (or
 * exemplar, when that asset is missing). */
int lbd_sched_check_exn_header(lbd_sched *s, const lb_spec *spec,
			       lb_error *err);

/* 1 when a decode's result (rc 0, or -1 with err) is a verdict on the
 * file itself, the same for every later decode of the same bytes by the
 * same settings (accepted, or refused for what it holds or its size);
 * 0 when it is not (out of memory, the store unreadable): then it is not
 * remembered. The verdict remembered is the decode's own error
 * (lb_map_decode_exemplar_guide's: "exemplar_normals: ..."): each answer
 * names the asset or the part itself. */
int lbd_exn_verdict(int rc, const lb_error *err);

/* The key a verdict on asset id as exemplar_normals is remembered by
 * (lbd_verifier_memo_*): a SHA-256 of the id and of the exemplar_guide
 * settings that change the decode (space, y, z, encoding, alpha, layer,
 * camera). The store's assets are immutable: the id stands for the
 * bytes. */
#define LBD_EXN_KEY_LEN 32
void lbd_exn_memo_key(const lb_spec *spec, const char *id,
		      unsigned char key[LBD_EXN_KEY_LEN]);

#endif
