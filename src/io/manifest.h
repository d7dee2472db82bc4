/* Which job a folder's frames belong to: the job's fingerprint and the
 * folder's manifest, DIR/litblit.json.
 *
 * The fingerprint is the SHA-256 of the canonical job document: the job as
 * lb_job_to_json writes it, every input (exemplar, normals, position)
 * replaced by the SHA-256 of its bytes, and without what does not change a
 * frame's pixels: the name, fps, the layer list, output.compression (and,
 * never in the document, the frame range, threads and output paths). Two
 * runs agree on it whatever machine, chunk, range or folder they render,
 * and differ when a frame's pixels could.
 *
 * The manifest holds the fingerprint, the canonical job and the fps (for
 * `litblit encode`). */
#ifndef LB_MANIFEST_H
#define LB_MANIFEST_H

#include <jansson.h>

#include "core/error.h"
#include "core/spec.h"

#define LB_MANIFEST_NAME "litblit.json"
#define LB_MANIFEST_MAX_BYTES ((size_t)32 << 20)
/* "sha256:" and 64 lowercase hex digits, and the NUL */
#define LB_DIGEST_SIZE 72

/* "sha256:<hex>" of the bytes of file `path` (read in pieces) into out.
 * 0, or -1 with LB_EIO naming the path. */
int lb_file_sha256(const char *path, char out[LB_DIGEST_SIZE], lb_error *err);

/* The manifest of `spec`'s frames (inputs as file paths, read here to hash
 * them): { "litblit_frames": 1, "fingerprint": "sha256:...", "fps": X,
 * "job": the canonical document }. New reference, or NULL with err (an
 * input unreadable, named; no memory). */
json_t *lb_manifest_new(const lb_spec *spec, lb_error *err);

/* Make `dir` (an existing folder) the folder of the manifest's job:
 * - DIR/litblit.json has the same fingerprint: 0 (it is rewritten,
 *   atomically, when its other fields, such as fps, changed);
 * - it has another fingerprint, or is no manifest: -1 with LB_EINVAL,
 *   "output folder 'DIR': its frames belong to another job (params.k
 *   differs)", unless `overwrite`, which replaces it;
 * - there is none, but DIR holds frame files (frame_NNNN.png,
 *   <layer>_NNNN.png: an older litblit's, or the manifest was removed):
 *   -1 with LB_EINVAL saying so, unless `overwrite`;
 * - otherwise it is created. The creation is exclusive (link(2) of a
 *   finished temporary file): of several runs starting at once on an
 *   empty folder, one creates it and the others compare with it, so
 *   two different jobs never both go on.
 * Other failures: -1 with LB_EIO / LB_ENOSPACE / LB_ENOMEM. */
int lb_manifest_claim(const char *dir, const json_t *manifest, int overwrite,
		      lb_error *err);

/* The fps a folder's manifest records, into *fps: 1 when DIR/litblit.json
 * is there and says it, 0 when there is none, -1 with LB_EFORMAT / LB_EIO
 * naming the file when it cannot be read or is no manifest. */
int lb_manifest_fps(const char *dir, double *fps, lb_error *err);

#endif
