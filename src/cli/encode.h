/* Frames into an animation file: `litblit encode DIR -o OUT` (a folder of
 * frames, such as a render farm's output) and `litblit render
 * --animation OUT` (the frames it just rendered) share the writing. */
#ifndef LB_CLI_ENCODE_H
#define LB_CLI_ENCODE_H

#include "io/anim.h"

/* Decode the PNG files paths[0..n-1] in this order and write them to
 * `out` as one animation (o->format, fps, quality, background), through a
 * temporary file beside it renamed into place, so `out` is either the old
 * file or the whole new one. Every frame must have the first's size.
 * Prints what it wrote or the error (naming the file); returns the exit
 * status: LB_EXIT_USAGE for a missing, corrupt or mis-sized frame,
 * LB_EXIT_FAIL when the file cannot be written. */
int lb_cli_write_animation(char *const *paths, int n, const char *out,
			   const lb_anim_opts *o);

#endif
