/* MP4 (H.264 by libx264, yuv420p, composited on the background colour)
 * and WebM (VP9 by libvpx, yuva420p: the alpha travels as VP9's second
 * stream, which the WebM muxer flags with AlphaMode) through libavcodec,
 * libavformat and libswscale. RGB becomes BT.601 limited-range YUV, and the
 * stream says so. 4:2:0 needs even sizes: an odd last column or row is
 * repeated. Frame i has pts i in a time base of 1/fps. */
#include "config.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>

#include "io/anim_av.h"
#include "io/anim_int.h"

/* Encoder threads: fixed, so the file does not depend on the machine. */
#define VIDEO_THREADS 2
#define MP4_DEFAULT_CRF 18
#define WEBM_DEFAULT_CRF 24

typedef struct video_out {
	lb_av_out out;
	struct SwsContext *sws;
	AVFrame *frame;
	unsigned char *staging;	/* W x H RGB24 (mp4) or RGBA (webm) */
	int W, H;		/* even sizes */
	int bpp;		/* bytes per staging pixel */
	int mp4;
} video_out;

static void video_free(lb_anim *a);

/* The CRF for quality q (-1 = default). */
static int
crf_of(int mp4, int q)
{
	if (q < 0)
		return mp4 ? MP4_DEFAULT_CRF : WEBM_DEFAULT_CRF;
	/* H.264's CRF 0 is lossless, a profile few players decode: 1..51 */
	return mp4 ? 51 - (q * 50 + 50) / 100 : 63 - (q * 63 + 50) / 100;
}

static int
video_open(lb_anim *a, lb_error *err)
{
	video_out *v = calloc(1, sizeof *v);
	lb_av_spec s;
	AVRational fps = lb_av_fps(a->opts.fps);
	char num[32];
	int r, gop;

	if (v == NULL)
		return lb_error_nomem(err, "video writer");
	a->impl = v;
	v->mp4 = a->opts.format == LB_ANIM_MP4;
	v->W = a->w + (a->w & 1);
	v->H = a->h + (a->h & 1);
	v->bpp = v->mp4 ? 3 : 4;
	memset(&s, 0, sizeof s);
	s.muxer = v->mp4 ? "mp4" : "webm";
	s.encoder = v->mp4 ? "libx264" : "libvpx-vp9";
	s.w = v->W;
	s.h = v->H;
	s.pix_fmt = v->mp4 ? AV_PIX_FMT_YUV420P : AV_PIX_FMT_YUVA420P;
	s.framerate = fps;
	s.time_base = av_inv_q(fps);
	s.threads = VIDEO_THREADS;
	s.colorspace = AVCOL_SPC_SMPTE170M;
	s.primaries = AVCOL_PRI_BT709;		/* sRGB's primaries */
	s.trc = AVCOL_TRC_IEC61966_2_1;		/* sRGB */
	s.range = AVCOL_RANGE_MPEG;
	snprintf(num, sizeof num, "%d", crf_of(v->mp4, a->opts.quality));
	/* a key frame every 2 s at most, so players seek quickly */
	gop = (int)lrint(2 * a->opts.fps);
	gop = gop < 1 ? 1 : gop > 600 ? 600 : gop;
	if (v->mp4) {
		av_dict_set(&s.enc_opts, "crf", num, 0);
		av_dict_set(&s.enc_opts, "preset", "medium", 0);
		av_dict_set(&s.enc_opts, "profile", "high", 0);
		av_dict_set_int(&s.enc_opts, "g", gop, 0);
		/* the index first, so a browser plays while it downloads */
		av_dict_set(&s.mux_opts, "movflags", "+faststart", 0);
	} else {
		av_dict_set(&s.enc_opts, "crf", num, 0);
		av_dict_set(&s.enc_opts, "b", "0", 0);	/* constant quality */
		av_dict_set(&s.enc_opts, "deadline", "good", 0);
		av_dict_set(&s.enc_opts, "cpu-used", "4", 0);
		av_dict_set(&s.enc_opts, "row-mt", "1", 0);
		av_dict_set_int(&s.enc_opts, "g", gop, 0);
	}
	if (lb_av_out_open(&v->out, a->path, &s, err) < 0)
		goto fail;

	v->sws = sws_getContext(v->W, v->H,
				v->mp4 ? AV_PIX_FMT_RGB24 : AV_PIX_FMT_RGBA,
				v->W, v->H, s.pix_fmt,
				SWS_BICUBIC | SWS_ACCURATE_RND | SWS_FULL_CHR_H_INP,
				NULL, NULL, NULL);
	v->frame = av_frame_alloc();
	v->staging = malloc((size_t)v->W * (size_t)v->H * (size_t)v->bpp);
	if (v->sws == NULL || v->frame == NULL || v->staging == NULL) {
		lb_error_nomem(err, "video frame");
		goto fail;
	}
	/* full-range RGB in, limited-range BT.601 out */
	sws_setColorspaceDetails(v->sws, sws_getCoefficients(SWS_CS_ITU601), 1,
				 sws_getCoefficients(SWS_CS_ITU601), 0,
				 0, 1 << 16, 1 << 16);
	v->frame->format = s.pix_fmt;
	v->frame->width = v->W;
	v->frame->height = v->H;
	v->frame->colorspace = AVCOL_SPC_SMPTE170M;
	v->frame->color_primaries = AVCOL_PRI_BT709;
	v->frame->color_trc = AVCOL_TRC_IEC61966_2_1;
	v->frame->color_range = AVCOL_RANGE_MPEG;
	r = av_frame_get_buffer(v->frame, 0);
	if (r < 0) {
		lb_av_error(err, r, a->path, "video frame");
		goto fail;
	}
	return 0;
fail:
	video_free(a);
	return -1;
}

/* RGBA into the staging buffer: composited on the background (mp4) or as
 * is (webm), the odd last column and row repeated. */
static void
stage(lb_anim *a, video_out *v, const unsigned char *rgba)
{
	const unsigned char *bg = a->opts.background;
	size_t drow = (size_t)v->W * (size_t)v->bpp;

	for (int y = 0; y < a->h; y++) {
		const unsigned char *s = rgba + (size_t)y * (size_t)a->w * 4;
		unsigned char *d = v->staging + (size_t)y * drow;

		if (v->mp4) {
			for (int x = 0; x < a->w; x++, s += 4, d += 3) {
				unsigned al = s[3], be = 255 - al;

				for (int k = 0; k < 3; k++)
					d[k] = (unsigned char)((s[k] * al +
								bg[k] * be + 127) / 255);
			}
		} else {
			memcpy(d, s, (size_t)a->w * 4);
			d += (size_t)a->w * 4;
		}
		if (v->W != a->w)
			memcpy(d, d - v->bpp, (size_t)v->bpp);
	}
	if (v->H != a->h)
		memcpy(v->staging + (size_t)a->h * drow,
		       v->staging + (size_t)(a->h - 1) * drow, drow);
}

static int
video_add(lb_anim *a, const unsigned char *rgba, lb_error *err)
{
	video_out *v = a->impl;
	const uint8_t *src[4] = { v->staging, NULL, NULL, NULL };
	int stride[4] = { v->W * v->bpp, 0, 0, 0 };
	int r;

	/* the encoder may still hold the last frame's buffer */
	r = av_frame_make_writable(v->frame);
	if (r < 0)
		return lb_av_error(err, r, a->path, "video frame");
	stage(a, v, rgba);
	sws_scale(v->sws, src, stride, 0, v->H, v->frame->data,
		  v->frame->linesize);
	v->frame->pts = a->count;
	return lb_av_out_send(&v->out, v->frame, err);
}

static int
video_finish(lb_anim *a, lb_error *err)
{
	video_out *v = a->impl;

	return lb_av_out_finish(&v->out, err);
}

static void
video_free(lb_anim *a)
{
	video_out *v = a->impl;

	if (v == NULL)
		return;
	lb_av_out_free(&v->out);
	sws_freeContext(v->sws);
	av_frame_free(&v->frame);
	free(v->staging);
	free(v);
	a->impl = NULL;
}

const lb_anim_backend lb_anim_video_backend = {
	video_open, video_add, video_finish, video_free
};
