/* Inside the animation writer (anim.c): what a format's backend gives it.
 * anim.c checks the arguments and turns every frame into 8-bit RGBA; a
 * backend (anim_webp.c, anim_video.c, anim_gif.c) only encodes. */
#ifndef LB_ANIM_INT_H
#define LB_ANIM_INT_H

#include <math.h>
#include <stdint.h>

#include "io/anim.h"

typedef struct lb_anim_backend {
	/* Open the file a->path and the encoder for a->w x a->h frames as
	 * a->opts says; on success a->impl is the backend's. 0, or -1 with err and
	 * nothing left open. */
	int (*open)(lb_anim *a, lb_error *err);
	/* Encode frame a->count (straight RGBA, w * h * 4 bytes, tightly
	 * packed). 0 or -1 with err. */
	int (*add)(lb_anim *a, const unsigned char *rgba, lb_error *err);
	/* Flush, write the trailer, fsync the file. 0 or -1 with err. */
	int (*finish)(lb_anim *a, lb_error *err);
	/* Free a->impl (finished or not); impl NULL is a no-op. */
	void (*free)(lb_anim *a);
} lb_anim_backend;

struct lb_anim {
	const lb_anim_backend *be;
	lb_anim_opts opts;
	int w, h;
	int count;		/* frames added */
	unsigned char *rgba;	/* the frame being added, w * h * 4 */
	char *path;		/* for messages */
	void *impl;
};

extern const lb_anim_backend lb_anim_webp_backend;
extern const lb_anim_backend lb_anim_video_backend;	/* MP4, WebM */
extern const lb_anim_backend lb_anim_gif_backend;

/* Frame i's start in milliseconds, round(i * 1000 / fps): the durations
 * (differences) then add up to the animation's length whatever the fps. */
static inline int64_t
lb_anim_ms(int64_t i, double fps)
{
	return (int64_t)llround((double)i * 1000.0 / fps);
}

#endif
