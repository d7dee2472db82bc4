/* Inside the animation writer: one FFmpeg encoder feeding one muxer into a
 * file (the MP4/WebM and GIF backends share it), and FFmpeg's errors as
 * lb_error messages. */
#ifndef LB_ANIM_AV_H
#define LB_ANIM_AV_H

#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>

#include "core/error.h"

typedef struct lb_av_out {
	AVFormatContext *fmt;
	AVCodecContext *enc;
	AVStream *st;
	AVPacket *pkt;
	const char *path;	/* not owned */
} lb_av_out;

/* What to open: muxer and encoder by name, the frames' size and pixel
 * format, the codec's time base (a frame's pts counts in it), thread count
 * (fixed, so the bytes do not depend on the machine's cores). */
typedef struct lb_av_spec {
	const char *muxer, *encoder;
	int w, h;
	enum AVPixelFormat pix_fmt;
	AVRational time_base;
	AVRational framerate;
	int threads;
	AVDictionary *enc_opts;	/* options for the encoder (consumed) */
	AVDictionary *mux_opts;	/* options for the muxer (consumed) */
	/* colour tags, 0 = unspecified (GIF) */
	enum AVColorSpace colorspace;
	enum AVColorPrimaries primaries;
	enum AVColorTransferCharacteristic trc;
	enum AVColorRange range;
} lb_av_spec;

/* Route FFmpeg's log into a per-thread buffer (once per process) so that
 * nothing is printed and lb_av_error can quote the library's reason. */
void lb_av_log_init(void);

/* Forget the last logged line of this thread (before a call whose errors
 * lb_av_error will report). */
void lb_av_log_clear(void);

/* An FFmpeg failure (averr < 0) of `what` on `path` as err: the code from
 * the errno inside (ENOSPC -> LB_ENOSPACE, ENOMEM -> LB_ENOMEM, others
 * LB_EIO / LB_EFORMAT) and a message with av_strerror's text and the last
 * error FFmpeg logged on this thread. Returns -1. */
int lb_av_error(lb_error *err, int averr, const char *path, const char *what);

/* Open encoder and muxer, create `path`, write the header. 0, or -1 with
 * err and *o cleared (nothing open). The spec's dictionaries are freed. */
int lb_av_out_open(lb_av_out *o, const char *path, lb_av_spec *s,
		   lb_error *err);

/* Encode `frame` (its pts in the time base; NULL flushes the encoder) and
 * mux every packet that comes out, each lasting one frame. 0 or -1. */
int lb_av_out_send(lb_av_out *o, AVFrame *frame, lb_error *err);

/* Flush the encoder, write the trailer, close and fsync the file. 0 or -1
 * with err. *o still needs lb_av_out_free. */
int lb_av_out_finish(lb_av_out *o, lb_error *err);

/* Free everything (closing the file if open); a cleared *o is a no-op. */
void lb_av_out_free(lb_av_out *o);

/* fps as an exact-enough rational (23.976 -> 2997/125). */
AVRational lb_av_fps(double fps);

#endif
