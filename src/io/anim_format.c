/* Animation formats by name, extension and media type, the default
 * options and their checks: what a program that only names or validates
 * an animation needs (the daemon, which has the CLI encode), without the
 * codec libraries the writer (anim.c) links. */
#include "io/anim.h"

#include <math.h>
#include <string.h>
#include <strings.h>

static const struct {
	const char *name, *mime;
} formats[LB_ANIM_NFORMATS] = {
	[LB_ANIM_WEBP] = { "webp", "image/webp" },
	[LB_ANIM_MP4] = { "mp4", "video/mp4" },
	[LB_ANIM_WEBM] = { "webm", "video/webm" },
	[LB_ANIM_GIF] = { "gif", "image/gif" },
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

static int
hexval(int c)
{
	return c >= '0' && c <= '9' ? c - '0' :
	       c >= 'a' && c <= 'f' ? c - 'a' + 10 :
	       c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
}

int
lb_anim_parse_background(const char *s, unsigned char rgb[3])
{
	const char *p = s != NULL && s[0] == '#' ? s + 1 : s;
	unsigned char v[3];

	if (p == NULL || strlen(p) != 6)
		return -1;
	for (int i = 0; i < 3; i++) {
		int hi = hexval(p[2 * i]), lo = hexval(p[2 * i + 1]);

		if (hi < 0 || lo < 0)
			return -1;
		v[i] = (unsigned char)(hi * 16 + lo);
	}
	memcpy(rgb, v, sizeof v);
	return 0;
}

int
lb_anim_check(int w, int h, const lb_anim_opts *o, lb_error *err)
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

