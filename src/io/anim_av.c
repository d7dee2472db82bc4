/* One FFmpeg encoder into one muxer, for the video and GIF backends. The
 * library logs through av_log; a callback installed once keeps the last
 * error line per thread (so concurrent writers do not mix reasons) and
 * prints nothing. */
#include "config.h"

#include "io/anim_av.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include <libavutil/opt.h>

static _Thread_local char last_log[256];

static void
log_cb(void *avcl, int level, const char *fmt, va_list ap)
{
	char line[sizeof last_log];
	int prefix = 1;
	size_t n;

	if (level > AV_LOG_ERROR)
		return;
	av_log_format_line2(avcl, level, fmt, ap, line, sizeof line, &prefix);
	n = strlen(line);
	while (n > 0 && (line[n - 1] == '\n' || line[n - 1] == ' '))
		line[--n] = '\0';
	if (n > 0)
		memcpy(last_log, line, n + 1);
}

static void
log_install(void)
{
	av_log_set_callback(log_cb);
}

void
lb_av_log_init(void)
{
	static pthread_once_t once = PTHREAD_ONCE_INIT;

	pthread_once(&once, log_install);
}

void
lb_av_log_clear(void)
{
	last_log[0] = '\0';
}

int
lb_av_error(lb_error *err, int averr, const char *path, const char *what)
{
	char text[AV_ERROR_MAX_STRING_SIZE];
	lb_errcode code = LB_EFORMAT;

	if (averr == AVERROR(ENOSPC) || averr == AVERROR(EDQUOT))
		code = LB_ENOSPACE;
	else if (averr == AVERROR(ENOMEM))
		code = LB_ENOMEM;
	else if (averr == AVERROR(EIO) || averr == AVERROR(EACCES) ||
		 averr == AVERROR(ENOENT) || averr == AVERROR(EROFS) ||
		 averr == AVERROR(ENOTDIR) || averr == AVERROR(EISDIR) ||
		 averr == AVERROR(EPERM))
		code = LB_EIO;
	av_strerror(averr, text, sizeof text);
	if (last_log[0])
		lb_error_set(err, code, NULL, "%s: %s: %s (%s)", path, what,
			     text, last_log);
	else
		lb_error_set(err, code, NULL, "%s: %s: %s", path, what, text);
	last_log[0] = '\0';
	return -1;
}

AVRational
lb_av_fps(double fps)
{
	return av_d2q(fps, 1 << 20);
}

int
lb_av_out_open(lb_av_out *o, const char *path, lb_av_spec *s, lb_error *err)
{
	const AVCodec *codec;
	int r;

	memset(o, 0, sizeof *o);
	o->path = path;
	lb_av_log_init();
	lb_av_log_clear();
	codec = avcodec_find_encoder_by_name(s->encoder);
	if (codec == NULL) {
		lb_error_set(err, LB_EFORMAT, NULL,
			     "%s: this FFmpeg has no %s encoder", path,
			     s->encoder);
		goto fail;
	}
	r = avformat_alloc_output_context2(&o->fmt, NULL, s->muxer, path);
	if (r < 0) {
		lb_av_error(err, r, path, s->muxer);
		goto fail;
	}
	o->enc = avcodec_alloc_context3(codec);
	o->pkt = av_packet_alloc();
	o->st = avformat_new_stream(o->fmt, NULL);
	if (o->enc == NULL || o->pkt == NULL || o->st == NULL) {
		lb_error_nomem(err, "encoder");
		goto fail;
	}
	o->enc->width = s->w;
	o->enc->height = s->h;
	o->enc->pix_fmt = s->pix_fmt;
	o->enc->time_base = s->time_base;
	o->enc->framerate = s->framerate;
	o->enc->sample_aspect_ratio = (AVRational){ 1, 1 };
	o->enc->thread_count = s->threads;
	o->enc->colorspace = s->colorspace;
	o->enc->color_primaries = s->primaries;
	o->enc->color_trc = s->trc;
	o->enc->color_range = s->range;
	if (o->fmt->oformat->flags & AVFMT_GLOBALHEADER)
		o->enc->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
	r = avcodec_open2(o->enc, codec, &s->enc_opts);
	if (r < 0) {
		lb_av_error(err, r, path, s->encoder);
		goto fail;
	}
	r = avcodec_parameters_from_context(o->st->codecpar, o->enc);
	if (r < 0) {
		lb_av_error(err, r, path, s->encoder);
		goto fail;
	}
	o->st->time_base = s->time_base;
	o->st->avg_frame_rate = s->framerate;
	o->st->r_frame_rate = s->framerate;
	o->st->sample_aspect_ratio = o->enc->sample_aspect_ratio;
	r = avio_open(&o->fmt->pb, path, AVIO_FLAG_WRITE);
	if (r < 0) {
		lb_av_error(err, r, path, "cannot create the file");
		goto fail;
	}
	r = avformat_write_header(o->fmt, &s->mux_opts);
	if (r < 0) {
		lb_av_error(err, r, path, "writing the header");
		goto fail;
	}
	av_dict_free(&s->enc_opts);
	av_dict_free(&s->mux_opts);
	return 0;
fail:
	av_dict_free(&s->enc_opts);
	av_dict_free(&s->mux_opts);
	lb_av_out_free(o);
	return -1;
}

/* Mux every packet the encoder has ready. */
static int
drain(lb_av_out *o, lb_error *err)
{
	for (;;) {
		int r = avcodec_receive_packet(o->enc, o->pkt);

		if (r == AVERROR(EAGAIN) || r == AVERROR_EOF)
			return 0;
		if (r < 0)
			return lb_av_error(err, r, o->path, "encoding");
		if (o->pkt->duration == 0)
			o->pkt->duration = 1;
		av_packet_rescale_ts(o->pkt, o->enc->time_base, o->st->time_base);
		o->pkt->stream_index = o->st->index;
		r = av_interleaved_write_frame(o->fmt, o->pkt);
		if (r < 0)
			return lb_av_error(err, r, o->path, "writing");
	}
}

int
lb_av_out_send(lb_av_out *o, AVFrame *frame, lb_error *err)
{
	int r;

	lb_av_log_clear();
	r = avcodec_send_frame(o->enc, frame);
	if (r < 0)
		return lb_av_error(err, r, o->path, "encoding");
	return drain(o, err);
}

int
lb_av_out_finish(lb_av_out *o, lb_error *err)
{
	int r, fd;

	if (lb_av_out_send(o, NULL, err) < 0)
		return -1;
	r = av_write_trailer(o->fmt);
	if (r < 0)
		return lb_av_error(err, r, o->path, "writing the trailer");
	r = avio_closep(&o->fmt->pb);
	if (r < 0)
		return lb_av_error(err, r, o->path, "closing");
	/* avio hides its descriptor; any descriptor of the file syncs it */
	fd = open(o->path, O_RDONLY | O_CLOEXEC);
	if (fd < 0 || fsync(fd) < 0) {
		int e = errno;

		if (fd >= 0)
			close(fd);
		return lb_error_set(err, e == ENOSPC || e == EDQUOT ?
				    LB_ENOSPACE : LB_EIO, NULL,
				    "cannot write %s: %s (syncing it)", o->path,
				    LB_STRERROR(e));
	}
	close(fd);
	return 0;
}

void
lb_av_out_free(lb_av_out *o)
{
	if (o->fmt != NULL) {
		if (o->fmt->pb != NULL)
			avio_closep(&o->fmt->pb);
		avformat_free_context(o->fmt);
	}
	avcodec_free_context(&o->enc);
	av_packet_free(&o->pkt);
	memset(o, 0, sizeof *o);
}
