/* The animation writer's front: argument checks (anim_format.c), and the
 * conversion of any 8/16-bit raster to the 8-bit straight RGBA every
 * backend takes. */
#include "io/anim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "io/anim_int.h"

static const lb_anim_backend *const backends[LB_ANIM_NFORMATS] = {
	[LB_ANIM_WEBP] = &lb_anim_webp_backend,
	[LB_ANIM_MP4] = &lb_anim_video_backend,
	[LB_ANIM_WEBM] = &lb_anim_video_backend,
	[LB_ANIM_GIF] = &lb_anim_gif_backend,
};

lb_anim *
lb_anim_open(const char *path, int w, int h, const lb_anim_opts *o,
	     lb_error *err)
{
	lb_anim *a = NULL;
	size_t bytes;

	if (lb_anim_check(w, h, o, err) < 0)
		return NULL;
	if (lb_size_mul((size_t)w * (size_t)h, 4, 1, LB_IMAGE_MAX_BYTES,
			&bytes, err) < 0)
		return NULL;
	a = calloc(1, sizeof *a);
	if (a == NULL)
		goto nomem;
	a->be = backends[o->format];
	a->opts = *o;
	a->w = w;
	a->h = h;
	a->rgba = malloc(bytes);
	a->path = strdup(path);
	if (a->rgba == NULL || a->path == NULL)
		goto nomem;
	if (a->be->open(a, err) < 0)
		goto fail;
	return a;
nomem:
	lb_error_nomem(err, "animation frame");
fail:
	if (a != NULL) {
		free(a->rgba);
		free(a->path);
		free(a);
	}
	return NULL;
}

/* A 16-bit sample to 8 bits, rounded: v * 255 / 65535. */
static inline unsigned char
to8(uint16_t v)
{
	return (unsigned char)(((uint32_t)v * 255u + 32767u) / 65535u);
}

/* Any 1..4-channel 8/16-bit raster as straight RGBA8 in a->rgba. */
static void
to_rgba(lb_anim *a, const lb_raster *r)
{
	int c = r->channels;

	for (int y = 0; y < r->h; y++) {
		const unsigned char *row = r->data + (size_t)y * r->stride;
		unsigned char *o = a->rgba + (size_t)y * (size_t)r->w * 4;

		for (int x = 0; x < r->w; x++, o += 4) {
			unsigned char s[4];

			for (int k = 0; k < c; k++)
				s[k] = r->depth == 8 ? row[(size_t)x * c + k] :
				       to8(((const uint16_t *)row)[(size_t)x * c + k]);
			if (c <= 2) {
				o[0] = o[1] = o[2] = s[0];
				o[3] = c == 2 ? s[1] : 255;
			} else {
				o[0] = s[0];
				o[1] = s[1];
				o[2] = s[2];
				o[3] = c == 4 ? s[3] : 255;
			}
		}
	}
}

int
lb_anim_add(lb_anim *a, const lb_raster *frame, lb_error *err)
{
	if (frame->w != a->w || frame->h != a->h)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "frame %d is %dx%d, the animation %dx%d",
				    a->count, frame->w, frame->h, a->w, a->h);
	if (frame->channels < 1 || frame->channels > 4 ||
	    (frame->depth != 8 && frame->depth != 16))
		return lb_error_set(err, LB_EINVAL, NULL,
				    "frame %d has %d channels of %d bits (an animation takes 1..4 channels of 8 or 16 bits)",
				    a->count, frame->channels, frame->depth);
	if (frame->data == NULL ||
	    frame->stride < (size_t)frame->w * (size_t)frame->channels *
			    (size_t)(frame->depth / 8))
		return lb_error_set(err, LB_EINVAL, NULL,
				    "frame %d: rows of %zu bytes are too short",
				    a->count, frame->stride);
	if (a->count == INT32_MAX)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "too many frames for one animation");
	to_rgba(a, frame);
	if (a->be->add(a, a->rgba, err) < 0)
		return -1;
	a->count++;
	return 0;
}

static void
anim_free(lb_anim *a)
{
	a->be->free(a);
	free(a->rgba);
	free(a->path);
	free(a);
}

int
lb_anim_close(lb_anim *a, lb_error *err)
{
	int rc;

	if (a->count == 0)
		rc = lb_error_set(err, LB_EINVAL, NULL,
				  "%s: an animation needs at least one frame",
				  a->path);
	else
		rc = a->be->finish(a, err);
	anim_free(a);
	return rc;
}

void
lb_anim_abort(lb_anim *a)
{
	if (a != NULL)
		anim_free(a);
}
