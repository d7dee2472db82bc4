/* File probing for the scheduler's checks, exports and recovery
 * (sched_recover.c): the size of a frame or a normal map from its file. */
#ifndef LBD_SCHED_INT_H
#define LBD_SCHED_INT_H

#include <stdint.h>

#include "core/spec.h"
#include "io/png.h"

/* The header of a PNG file, from its first bytes (sched_recover.c): 0,
 * or -1 when it is no PNG or cannot be read. */
int lbd_png_file_info(const char *path, uint64_t max_pixels, lb_png_info *info);

/* Size of a normal-map file: a PNG's from its first bytes, an EXR's from
 * its header (the whole file is read: its header has no fixed length). 0,
 * or -1. */
int lbd_map_file_size(const char *path, const lb_spec *spec,
		      uint64_t max_pixels, int *w, int *h);

#endif
