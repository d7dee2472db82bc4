/* The inputs of a job: the exemplar (the painting, with its own normal map
 * when it is not a lit sphere) and the character's normal maps. */
#ifndef LITBLIT_INPUTS_H
#define LITBLIT_INPUTS_H

#include <stddef.h>
#include <stdint.h>

#include <litblit/report.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The largest input, in pixels (width times height), that the library
 * decodes: larger files fail with LB_STATUS_LIMIT before their pixels are
 * allocated. Files over 1 GiB are refused likewise. */
#define LB_MAX_INPUT_PIXELS 16777216u

/* An exemplar: the painted image, decoded. By default it is a lit sphere
 * (the painting of a sphere lit as the character should be, the disc
 * filling the image); with lb_exemplar_load_normals it can be any
 * painting of a subject whose normal map is known. */
typedef struct lb_exemplar lb_exemplar;

/* Read and decode a PNG exemplar (gray, gray and alpha, RGB or RGBA, 8 or
 * 16 bits; the samples as stored, no gamma or colour profile applied).
 * NULL, with the report naming the file and the problem, when it cannot
 * be read or is no valid PNG. */
lb_exemplar *lb_exemplar_load(const char *path, lb_report *report);

/* lb_exemplar_load of a PNG file held in memory (len bytes at data),
 * which the exemplar does not keep. */
lb_exemplar *lb_exemplar_decode(const void *data, size_t len,
				lb_report *report);

/* An exemplar from 8-bit RGBA pixels in memory: w x h pixels, row y at
 * rgba + y * stride (stride >= 4 * w), straight (not premultiplied)
 * alpha. The pixels are copied. */
lb_exemplar *lb_exemplar_from_rgba(const uint8_t *rgba, int w, int h,
				   size_t stride, lb_report *report);

/* Give the exemplar its own normal map (the job's "exemplar_normals"): a
 * PNG or OpenEXR file the size of the painting, whose normals say where
 * the painting shows each orientation. It is decoded when a renderer is
 * made, by the settings' exemplar_guide.* conventions. The file is read
 * now and kept in memory. LB_STATUS_OK, or the status of the failure
 * (the report names the file). */
lb_status lb_exemplar_load_normals(lb_exemplar *ex, const char *path,
				   lb_report *report);

/* lb_exemplar_load_normals of a file held in memory (copied). */
lb_status lb_exemplar_decode_normals(lb_exemplar *ex, const void *data,
				     size_t len, lb_report *report);

/* The exemplar's size in pixels. */
int lb_exemplar_width(const lb_exemplar *ex);
int lb_exemplar_height(const lb_exemplar *ex);

/* Free the exemplar; NULL is a no-op. */
void lb_exemplar_free(lb_exemplar *ex);

/* A normal map of the character: a PNG (8 or 16 bits, RGB or RGBA,
 * packed as n * 0.5 + 0.5) or an OpenEXR file (half or float; Blender's
 * multilayer files too), optionally with a position pass. The file is
 * kept as it is in memory and decoded when it is rendered, by the
 * settings' guide.* conventions (space, y and z direction, encoding,
 * alpha, the EXR layer), so one map serves any settings. Its header is
 * checked when it is loaded. */
typedef struct lb_normals lb_normals;

/* Read a normal map file; NULL, with the report naming the file and the
 * problem, when it cannot be read or is neither a PNG nor an OpenEXR
 * file litblit reads. */
lb_normals *lb_normals_load(const char *path, lb_report *report);

/* lb_normals_load of a file held in memory (copied). */
lb_normals *lb_normals_decode(const void *data, size_t len,
			      lb_report *report);

/* Add the map's position pass (the job's "guide.position": PNG, or EXR
 * with a Position or P layer, the size of the map), which clusters the
 * surface rather than the normals, so that detail stays on a figure
 * that moves or deforms. The file is read now. LB_STATUS_OK, or the
 * status of the failure. */
lb_status lb_normals_load_position(lb_normals *map, const char *path,
				   lb_report *report);

/* lb_normals_load_position of a file held in memory (copied). */
lb_status lb_normals_decode_position(lb_normals *map, const void *data,
				     size_t len, lb_report *report);

/* The map's size in pixels, from its header. */
int lb_normals_width(const lb_normals *map);
int lb_normals_height(const lb_normals *map);

/* Free the map; NULL is a no-op. */
void lb_normals_free(lb_normals *map);

#ifdef __cplusplus
}
#endif

#endif
