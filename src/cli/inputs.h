/* The CLI's file-system side: paths relative to a job file, printf patterns
 * naming a normal-map sequence, and decoding inputs with messages that name
 * the file. */
#ifndef LB_CLI_INPUTS_H
#define LB_CLI_INPUTS_H

#include "core/error.h"
#include "core/guide.h"
#include "core/image.h"
#include "core/spec.h"

/* `dir`/`name` as a malloc'd string; `name` as is when it is absolute or
 * `dir` is NULL, empty or ".". NULL only when out of memory. */
char *lb_cli_path_join(const char *dir, const char *name);

/* The folder part of `path` ("." when it has none), malloc'd; NULL when out
 * of memory. */
char *lb_cli_dirname(const char *path);

/* An lb_job_resolve_fn: `ctx` is the job file's folder (const char *);
 * relative references become paths relative to it. */
int lb_cli_resolve_path(void *ctx, const char *field, const char *ref,
			char **out, lb_error *err);

/* 1 when `s` holds exactly one integer conversion (%d, %03d, %i, %u, with
 * "%%" for a literal percent sign) and so names a sequence. */
int lb_cli_is_pattern(const char *s);

/* Expand a sequence pattern to the files present: numbering starts at 0, or
 * at 1 when there is no file 0, else at the lowest number present (a
 * Blender render of frames 101..), and stops at the first missing one. On
 * success *names is a malloc'd array of *n malloc'd paths (the caller frees
 * both); -1 with an LB_EINVAL error on the "normals" field when not even
 * the first file exists or the pattern is malformed. */
int lb_cli_expand_pattern(const char *pattern, char ***names, int *n,
			  lb_error *err);

/* 1 when `path` exists and is not a folder. */
int lb_cli_file_exists(const char *path);

/* Size from a map's header, PNG or EXR (`layer`: the EXR layer, NULL =
 * auto; the whole file is read). 0 or -1 with err naming the file. */
int lb_cli_map_size(const char *path, const char *layer, int *w, int *h,
		    lb_error *err);

/* A sequence's maps share one size: every map of frames first..last, read
 * from their headers (PNG IHDR, EXR header: the first MiB of the file),
 * against map 0 (the first of the range when map 0 is not there). 0, or -1
 * with an LB_EINVAL error on normals[i] naming the first map that differs,
 * its path and both sizes (or the error of a header that does not read). */
int lb_cli_check_sizes(const lb_spec *spec, int first, int last,
		       lb_error *err);

/* Print on stderr, as "warning: PATH: ...", what core/inspect.h finds
 * wrong with the exemplar (ex, may be NULL; not for an exemplar with its
 * own normal map, which need not be a lit sphere) and with map `map` of
 * spec (decoded into g, may be NULL); the render goes on. */
void lb_cli_warn_inputs(const lb_spec *spec, const lb_image *ex, int map,
			const lb_guide *g);

/* Decode the exemplar's own normal map (spec->exemplar_normals, by
 * exemplar_guide's conventions: io/map.h); NULL with err naming the field
 * and the file. */
lb_guide *lb_cli_load_exemplar_normals(const lb_spec *spec, lb_error *err);

/* Print on stderr, as "warning: exemplar_normals: PATH: ...", what the
 * conventions' checks find wrong with the exemplar's decoded normal map
 * (naming the exemplar_guide key to change); the render goes on. */
void lb_cli_warn_exemplar_normals(const lb_spec *spec, const lb_guide *exn);

/* An error of the core about exemplar_normals, named by field id only
 * ("is 64x64, the exemplar is 96x96"): name the field and the file
 * ("exemplar_normals: PATH: is ..."). Any other error is left as it is. */
void lb_cli_exemplar_normals_error(const lb_spec *spec, lb_error *err);

/* Decode a PNG exemplar; NULL with err naming the file. */
lb_image *lb_cli_load_exemplar(const char *path, lb_error *err);

/* Decode spec's normal map `map` (PNG or EXR, by its guide conventions)
 * into a guide; NULL with err naming the file. */
lb_guide *lb_cli_load_map(const lb_spec *spec, int map, lb_error *err);

/* lb_cli_load_map with an EXR's chunks on up to `threads` threads (the
 * same guide at any count). */
lb_guide *lb_cli_load_map_threads(const lb_spec *spec, int map, int threads,
				  lb_error *err);

#endif
