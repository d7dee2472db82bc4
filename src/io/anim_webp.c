/* Animated WebP with libwebp's WebPAnimEncoder (libwebpmux): lossless by
 * default with exact RGB under transparent pixels (so a decoded frame
 * equals its source pixel for pixel), or lossy at a quality with the alpha
 * kept lossless. Frame i starts at round(i * 1000 / fps) ms, so the
 * durations add up to the length at any fps (23.976 too). The encoder
 * keeps the encoded frames in memory; finish assembles and writes them. */
#include "config.h"

#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include <webp/encode.h>
#include <webp/mux.h>

#include "io/anim_int.h"

typedef struct webp_out {
	FILE *f;
	WebPAnimEncoder *enc;
	WebPConfig config;
	WebPPicture pic;
	int pic_ok;
} webp_out;

static lb_errcode
errno_code(int e)
{
	return e == ENOSPC || e == EDQUOT ? LB_ENOSPACE : LB_EIO;
}

static int
webp_open(lb_anim *a, lb_error *err)
{
	const char *path = a->path;
	WebPAnimEncoderOptions eo;
	webp_out *w = calloc(1, sizeof *w);

	if (w == NULL)
		return lb_error_nomem(err, "webp writer");
	a->impl = w;
	if (!WebPAnimEncoderOptionsInit(&eo) || !WebPConfigInit(&w->config) ||
	    !WebPPictureInit(&w->pic)) {
		lb_error_set(err, LB_EINTERNAL, NULL,
			     "libwebp: version mismatch with its headers");
		goto fail;
	}
	eo.anim_params.loop_count = a->opts.loop;
	eo.anim_params.bgcolor = 0x00000000;	/* transparent black */
	eo.allow_mixed = 0;
	if (a->opts.quality < 0) {
		w->config.lossless = 1;
		w->config.exact = 1;
		/* the least effort: on the bench's 1024^2 golem frames it
		 * takes 44 ms a frame for 628 KB, against 152 ms for 605 KB at
		 * effort 50 / method 2 and 345 ms for 603 KB at libwebp's
		 * default 75 / 4 */
		w->config.quality = 0;
		w->config.method = 0;
	} else {
		w->config.lossless = 0;
		w->config.quality = (float)a->opts.quality;
		w->config.alpha_quality = 100;
		w->config.method = 4;
	}
	if (!WebPValidateConfig(&w->config)) {
		lb_error_set(err, LB_EINTERNAL, NULL, "libwebp: invalid settings");
		goto fail;
	}
	w->pic.use_argb = 1;
	w->pic.width = a->w;
	w->pic.height = a->h;
	if (!WebPPictureAlloc(&w->pic)) {
		lb_error_nomem(err, "webp frame");
		goto fail;
	}
	w->pic_ok = 1;
	w->enc = WebPAnimEncoderNew(a->w, a->h, &eo);
	if (w->enc == NULL) {
		lb_error_nomem(err, "webp encoder");
		goto fail;
	}
	w->f = fopen(path, "wbe");
	if (w->f == NULL) {
		int e = errno;

		lb_error_set(err, errno_code(e), NULL, "cannot create %s: %s",
			     path, LB_STRERROR(e));
		goto fail;
	}
	return 0;
fail:
	a->be->free(a);
	return -1;
}

static int
webp_add(lb_anim *a, const unsigned char *rgba, lb_error *err)
{
	webp_out *w = a->impl;
	int64_t ms = lb_anim_ms(a->count, a->opts.fps);

	if (ms > INT_MAX)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "%s: frame %d starts at %lld ms, past WebP's limit",
				    a->path, a->count, (long long)ms);
	if (!WebPPictureImportRGBA(&w->pic, rgba, a->w * 4))
		return lb_error_nomem(err, "webp frame");
	if (!WebPAnimEncoderAdd(w->enc, &w->pic, (int)ms, &w->config))
		return lb_error_set(err, w->pic.error_code == VP8_ENC_ERROR_OUT_OF_MEMORY ?
				    LB_ENOMEM : LB_EFORMAT, NULL,
				    "%s: libwebp: frame %d: %s", a->path,
				    a->count, WebPAnimEncoderGetError(w->enc));
	return 0;
}

static int
webp_finish(lb_anim *a, lb_error *err)
{
	webp_out *w = a->impl;
	int64_t end = lb_anim_ms(a->count, a->opts.fps);
	WebPData data;
	FILE *f;
	int rc = 0, e = 0;

	if (end > INT_MAX)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "%s: the animation is %lld ms long, past WebP's limit",
				    a->path, (long long)end);
	WebPDataInit(&data);
	/* the last frame's end (its duration) */
	if (!WebPAnimEncoderAdd(w->enc, NULL, (int)end, NULL) ||
	    !WebPAnimEncoderAssemble(w->enc, &data))
		return lb_error_set(err, LB_EFORMAT, NULL, "%s: libwebp: %s",
				    a->path, WebPAnimEncoderGetError(w->enc));
	f = w->f;
	w->f = NULL;
	if (fwrite(data.bytes, 1, data.size, f) != data.size || fflush(f) != 0 ||
	    fsync(fileno(f)) != 0) {
		e = errno;
		rc = -1;
	}
	if (fclose(f) != 0 && rc == 0) {
		e = errno;
		rc = -1;
	}
	WebPDataClear(&data);
	if (rc < 0)
		return lb_error_set(err, errno_code(e), NULL, "cannot write %s: %s",
				    a->path, LB_STRERROR(e));
	return 0;
}

static void
webp_free(lb_anim *a)
{
	webp_out *w = a->impl;

	if (w == NULL)
		return;
	if (w->f != NULL)
		fclose(w->f);
	WebPAnimEncoderDelete(w->enc);
	if (w->pic_ok)
		WebPPictureFree(&w->pic);
	free(w);
	a->impl = NULL;
}

const lb_anim_backend lb_anim_webp_backend = {
	webp_open, webp_add, webp_finish, webp_free
};
