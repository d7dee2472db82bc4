/* Normal maps and position passes in every format litblit reads, PNG and
 * OpenEXR, told apart by their first bytes and converted by the job's
 * guide conventions (lb_guide_conv_for). */
#ifndef LB_MAP_H
#define LB_MAP_H

#include <stddef.h>
#include <stdint.h>

#include "core/error.h"
#include "core/guide.h"
#include "core/image.h"
#include "core/spec.h"

/* The formats, by magic number. */
typedef enum lb_map_format {
	LB_MAP_UNKNOWN = 0,
	LB_MAP_PNG,
	LB_MAP_EXR
} lb_map_format;

lb_map_format lb_map_sniff(const void *buf, size_t len);

/* The MIME type of a format ("image/png", "image/x-exr"), NULL if none. */
const char *lb_map_mime(lb_map_format f);

/* The size of a map from its header, checked as a decode would (layer:
 * the EXR layer to look for, NULL = auto). 0, or -1 with err. */
int lb_map_probe(const void *buf, size_t len, uint64_t max_pixels,
		 const char *layer, int *w, int *h, lb_error *err);

/* lb_map_probe of a file: its first 64 bytes (a PNG's header), an EXR's
 * first MiB, then all of it only when that holds no whole EXR header
 * (layer: spec->layer; spec NULL = auto). 0, or
 * -1 with an error naming the path: LB_EIO (it cannot be opened or read,
 * or is a folder), LB_ELIMIT over 1 GiB, or lb_map_probe's ("PATH: not a
 * PNG or OpenEXR file (unknown signature)"). */
int lb_map_file_info(const char *path, const lb_spec *spec,
		     uint64_t max_pixels, int *w, int *h, lb_error *err);

/* Decode spec's normal map number `map` (for its camera) from memory into
 * its guide: PNG or EXR (spec->layer picks the EXR layer), at most
 * max_pixels (0 = the default limit). The samples of a map with alpha are
 * divided by alpha (premultiplied) as guide.alpha says; with auto, when
 * the fringe fits that reading (lb_inspect_alpha of a straight
 * decode, then decoded again): deterministic, the same for the CLI and the
 * daemon. g->stats.unpremultiplied says which. NULL with `err`; free with
 * lb_guide_free. */
lb_guide *lb_map_decode_guide(const void *buf, size_t len, uint64_t max_pixels,
			      const lb_spec *spec, int map, lb_error *err);

/* lb_map_decode_guide on up to `threads` threads (<= 1: the caller's
 * alone), the caller's one of them: an EXR's chunks are shared out
 * (lb_exr_decode_guide_threads), a PNG decodes on the caller's. The
 * guide and any error are the same whatever the count. For a caller with
 * cores idle while it decodes (a frame pool with fewer frames left than
 * threads); each thread holds its own chunk buffers. */
lb_guide *lb_map_decode_guide_threads(const void *buf, size_t len,
				      uint64_t max_pixels, const lb_spec *spec,
				      int map, int threads, lb_error *err);

/* lb_map_decode_guide of a file; the error names the path. */
lb_guide *lb_map_read_guide(const char *path, uint64_t max_pixels,
			    const lb_spec *spec, int map, lb_error *err);

/* lb_map_decode_guide_threads of a file; the error names the path. */
lb_guide *lb_map_read_guide_threads(const char *path, uint64_t max_pixels,
				    const lb_spec *spec, int map, int threads,
				    lb_error *err);

/* The exemplar's own normal map (spec->exemplar_normals) from memory,
 * decoded as lb_map_decode_guide decodes a map but by the conventions of
 * exemplar_guide (ex_space, ex_flip_y, ex_flip_z, ex_encoding,
 * ex_map_alpha, ex_layer, ex_camera; orthographic), and refused (LB_EFORMAT)
 * when core/inspect.h finds no normals in it (a photograph, the painting
 * itself: lb_inspect_map_warnings, which for a frame's map only warns).
 * NULL with `err`, whose field is exemplar_normals (field_id too) and
 * whose message starts with "exemplar_normals: " (the guide keys it names
 * are exemplar_guide's); free with lb_guide_free. */
lb_guide *lb_map_decode_exemplar_guide(const void *buf, size_t len,
				       uint64_t max_pixels,
				       const lb_spec *spec, lb_error *err);

/* lb_map_decode_exemplar_guide of a file; the error names the field,
 * then the path ("exemplar_normals: PATH: ..."). */
lb_guide *lb_map_read_exemplar_guide(const char *path, uint64_t max_pixels,
				     const lb_spec *spec, lb_error *err);

/* The warnings of lb_guide_warning about the exemplar's decoded map g (y
 * pointing inward at the silhouette, normals facing away), naming the
 * exemplar_guide keys to change, one per line into buf (size bytes,
 * always terminated); returns how many. */
int lb_map_exemplar_warnings(const lb_guide *g, const lb_spec *spec,
			     char *buf, size_t size);

/* A position pass from memory: its three channels as floats (EXR: the
 * layer *.Position, Position or P, else R, G, B; PNG: the samples in
 * [0, 1]), plus coverage as a fourth when it has alpha. NULL with `err`;
 * free with lb_image_free. */
lb_image *lb_map_decode_position(const void *buf, size_t len,
				 uint64_t max_pixels, lb_error *err);

/* lb_map_decode_position of a file; the error names the path. */
lb_image *lb_map_read_position(const char *path, uint64_t max_pixels,
			       lb_error *err);

/* Check an upload in either format without keeping its pixels (the
 * header, its limits, every row or chunk). 0, or -1 with the error a
 * decode would give (LB_EFORMAT naming the format, LB_ELIMIT). *format
 * (may be NULL) receives what it is. */
int lb_map_verify(const void *buf, size_t len, uint64_t max_pixels,
		  lb_map_format *format, lb_error *err);

#endif
