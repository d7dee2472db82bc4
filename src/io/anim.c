/* The animation writer's front: format names, options, argument checks and
 * the conversion of any 8/16-bit raster to the 8-bit straight RGBA every
 * backend takes. */
#include "io/anim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "io/anim_int.h"

static const struct {
	const char *name, *mime;
	const lb_anim_backend *be;
} formats[LB_ANIM_NFORMATS] = {
	[LB_ANIM_WEBP] = { "webp", "image/webp", &lb_anim_webp_backend },
	[LB_ANIM_MP4] = { "mp4", "video/mp4", &lb_anim_video_backend },
	[LB_ANIM_WEBM] = { "webm", "video/webm", &lb_anim_video_backend },
	[LB_ANIM_GIF] = { "gif", "image/gif", &lb_anim_gif_backend },
};

#define ACCEPTED "webp, mp4, webm, gif"

int
lb_anim_format_parse(const char *name, lb_anim_format *out, lb_error *err)
{
	for (int f = 0; f < LB_ANIM_NFORMATS; f++)
		if (name != NULL && strcasecmp(name, formats[f].name) == 0) {
			*out = (lb_anim_format)f;
			return 0;
		}
	return lb_error_set(err, LB_EINVAL, NULL,
			    "unknown animation format '%s' (" ACCEPTED ")",
			    name != NULL ? name : "");
}

int
lb_anim_format_from_path(const char *path, lb_anim_format *out, lb_error *err)
{
	const char *slash = strrchr(path, '/');
	const char *dot = strrchr(slash != NULL ? slash + 1 : path, '.');

	if (dot == NULL || dot[1] == '\0')
		return lb_error_set(err, LB_EINVAL, NULL,
				    "%s: no file extension to tell the animation format (.webp, .mp4, .webm, .gif)",
				    path);
	if (lb_anim_format_parse(dot + 1, out, NULL) == 0)
		return 0;
	return lb_error_set(err, LB_EINVAL, NULL,
			    "%s: unknown animation format '%s' (.webp, .mp4, .webm, .gif)",
			    path, dot + 1);
}

const char *
lb_anim_format_name(lb_anim_format f)
{
	return (unsigned)f < LB_ANIM_NFORMATS ? formats[f].name : NULL;
}

const char *
lb_anim_mime(lb_anim_format f)
{
	return (unsigned)f < LB_ANIM_NFORMATS ? formats[f].mime : NULL;
}

void
lb_anim_opts_init(lb_anim_opts *o)
{
	memset(o, 0, sizeof *o);
	o->format = LB_ANIM_WEBP;
	o->fps = 24;
	o->quality = -1;
	o->background[0] = o->background[1] = o->background[2] = 255;
	o->loop = 0;
}

int64_t
lb_anim_ms(int64_t i, double fps)
{
	return (int64_t)llround((double)i * 1000.0 / fps);
}

static int
check_opts(int w, int h, const lb_anim_opts *o, lb_error *err)
{
	const char *name = lb_anim_format_name(o->format);

	if (name == NULL)
		return lb_error_set(err, LB_EINVAL, "format",
				    "unknown animation format %d (" ACCEPTED ")",
				    (int)o->format);
	if (w < 1 || h < 1 || w > LB_IMAGE_MAX_SIDE || h > LB_IMAGE_MAX_SIDE)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "animation size %dx%d: width and height must be in 1..%d",
				    w, h, LB_IMAGE_MAX_SIDE);
	if (o->format == LB_ANIM_MP4 && (w > 16384 || h > 16384))
		return lb_error_set(err, LB_EINVAL, NULL,
				    "animation size %dx%d: H.264 (mp4) takes at most 16384 pixels a side",
				    w, h);
	if (!(o->fps > 0) || !isfinite(o->fps) || o->fps > LB_ANIM_MAX_FPS)
		return lb_error_set(err, LB_EINVAL, "fps",
				    "fps must be over 0 and at most %g, not %g",
				    LB_ANIM_MAX_FPS, o->fps);
	if (o->format == LB_ANIM_GIF && o->fps > LB_ANIM_GIF_MAX_FPS)
		return lb_error_set(err, LB_EINVAL, "fps",
				    "gif: at most %g fps (a GIF's frame delays are hundredths of a second, and players stretch any under 2/100 s), not %g",
				    LB_ANIM_GIF_MAX_FPS, o->fps);
	if (o->quality != -1 && (o->quality < 0 || o->quality > 100))
		return lb_error_set(err, LB_EINVAL, "quality",
				    "quality must be -1 (the format's default) or 0..100, not %d",
				    o->quality);
	if (o->loop < 0 || o->loop > 65535)
		return lb_error_set(err, LB_EINVAL, "loop",
				    "loop must be 0 (forever) or a count up to 65535, not %d",
				    o->loop);
	return 0;
}

lb_anim *
lb_anim_open(const char *path, int w, int h, const lb_anim_opts *o,
	     lb_error *err)
{
	lb_anim *a = NULL;
	size_t bytes;

	if (check_opts(w, h, o, err) < 0)
		return NULL;
	if (lb_size_mul((size_t)w * (size_t)h, 4, 1, LB_IMAGE_MAX_BYTES,
			&bytes, err) < 0)
		return NULL;
	a = calloc(1, sizeof *a);
	if (a == NULL)
		goto nomem;
	a->be = formats[o->format].be;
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
