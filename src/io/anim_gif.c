/* GIF: one 255-colour palette (plus a transparent entry) made from every
 * frame of the animation by libavfilter's palettegen, then each frame
 * mapped onto it by paletteuse (Sierra dithering; alpha under 128 becomes
 * transparent) and written by libavcodec's GIF encoder and libavformat's
 * GIF muxer, looping as asked. The palette needs all frames before the
 * first can be written, so they wait as raw RGBA in an unnamed temporary
 * file (in the output's folder when its filesystem has O_TMPFILE). */
/* O_TMPFILE */
#define _GNU_SOURCE
#include "config.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <libavfilter/avfilter.h>
#include <libavfilter/buffersink.h>
#include <libavfilter/buffersrc.h>
#include <libavutil/imgutils.h>

#include "io/anim_av.h"
#include "io/anim_int.h"

typedef struct gif_out {
	FILE *frames;		/* the RGBA frames, in order */
	AVFilterGraph *gen;	/* buffer -> palettegen -> buffersink */
	AVFilterContext *gen_in, *gen_out;
	AVRational tb;		/* 1/fps */
} gif_out;

static void gif_free(lb_anim *a);

static lb_errcode
errno_code(int e)
{
	return e == ENOSPC || e == EDQUOT ? LB_ENOSPACE : LB_EIO;
}

/* An unnamed file beside `path`, else in TMPDIR. */
static FILE *
temp_file(const char *path)
{
	const char *slash = strrchr(path, '/');
	char dir[4096];
	FILE *f = NULL;
	int fd;

	if (slash == NULL)
		snprintf(dir, sizeof dir, ".");
	else if ((size_t)(slash - path) < sizeof dir)
		snprintf(dir, sizeof dir, "%.*s", slash == path ? 1 : (int)(slash - path),
			 path);
	else
		return tmpfile();
	fd = open(dir, O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
	if (fd >= 0) {
		f = fdopen(fd, "w+b");
		if (f == NULL)
			close(fd);
	}
	return f != NULL ? f : tmpfile();
}

/* "buffer" source of RGBA frames (or the palette) named `name`. */
static int
add_source(AVFilterGraph *g, AVFilterContext **out, const char *name, int w,
	   int h, enum AVPixelFormat fmt, AVRational tb, const char *path,
	   lb_error *err)
{
	char args[160];
	int r;

	snprintf(args, sizeof args,
		 "video_size=%dx%d:pix_fmt=%d:time_base=%d/%d:pixel_aspect=1/1",
		 w, h, (int)fmt, tb.num, tb.den);
	r = avfilter_graph_create_filter(out, avfilter_get_by_name("buffer"),
					 name, args, NULL, g);
	return r < 0 ? lb_av_error(err, r, path, "gif: palette filter") : 0;
}

/* Link a -> [filter with args] -> b; a NULL filter links a to b. */
static int
chain(AVFilterGraph *g, AVFilterContext *a, int a_pad, const char *filter,
      const char *args, AVFilterContext **mid, AVFilterContext *b,
      const char *path, lb_error *err)
{
	AVFilterContext *f;
	int r;

	r = avfilter_graph_create_filter(&f, avfilter_get_by_name(filter),
					 filter, args, NULL, g);
	if (r >= 0)
		r = avfilter_link(a, (unsigned)a_pad, f, 0);
	if (r >= 0 && b != NULL)
		r = avfilter_link(f, 0, b, 0);
	if (r < 0)
		return lb_av_error(err, r, path, filter);
	if (mid != NULL)
		*mid = f;
	return 0;
}

static int
gif_open(lb_anim *a, lb_error *err)
{
	const char *path = a->path;
	gif_out *g = calloc(1, sizeof *g);
	AVFilterContext *pg;
	int r, fd;

	if (g == NULL)
		return lb_error_nomem(err, "gif writer");
	a->impl = g;
	lb_av_log_init();
	lb_av_log_clear();
	/* the file is written at close; make sure now that it can be */
	fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	if (fd < 0) {
		int e = errno;

		lb_error_set(err, errno_code(e), NULL, "cannot create %s: %s",
			     path, LB_STRERROR(e));
		goto fail;
	}
	close(fd);
	g->frames = temp_file(path);
	if (g->frames == NULL) {
		int e = errno;

		lb_error_set(err, errno_code(e), NULL,
			     "%s: cannot create a temporary file for the frames: %s",
			     path, LB_STRERROR(e));
		goto fail;
	}
	g->tb = av_inv_q(lb_av_fps(a->opts.fps));
	g->gen = avfilter_graph_alloc();
	if (g->gen == NULL) {
		lb_error_nomem(err, "gif palette");
		goto fail;
	}
	if (add_source(g->gen, &g->gen_in, "in", a->w, a->h, AV_PIX_FMT_RGBA,
		       g->tb, path, err) < 0)
		goto fail;
	r = avfilter_graph_create_filter(&g->gen_out,
					 avfilter_get_by_name("buffersink"),
					 "out", NULL, NULL, g->gen);
	if (r < 0) {
		lb_av_error(err, r, path, "gif: palette filter");
		goto fail;
	}
	if (chain(g->gen, g->gen_in, 0, "palettegen",
		  "max_colors=256:reserve_transparent=1:stats_mode=full", &pg,
		  g->gen_out, path, err) < 0)
		goto fail;
	r = avfilter_graph_config(g->gen, NULL);
	if (r < 0) {
		lb_av_error(err, r, path, "gif: palette filter");
		goto fail;
	}
	return 0;
fail:
	gif_free(a);
	return -1;
}

/* An RGBA AVFrame holding a copy of `rgba`, pts `pts`; NULL when out of
 * memory. */
static AVFrame *
rgba_frame(const lb_anim *a, const unsigned char *rgba, int64_t pts)
{
	AVFrame *f = av_frame_alloc();

	if (f == NULL)
		return NULL;
	f->format = AV_PIX_FMT_RGBA;
	f->width = a->w;
	f->height = a->h;
	f->sample_aspect_ratio = (AVRational){ 1, 1 };
	if (av_frame_get_buffer(f, 0) < 0) {
		av_frame_free(&f);
		return NULL;
	}
	av_image_copy_plane(f->data[0], f->linesize[0], rgba, a->w * 4,
			    a->w * 4, a->h);
	f->pts = pts;
	return f;
}

static int
gif_add(lb_anim *a, const unsigned char *rgba, lb_error *err)
{
	gif_out *g = a->impl;
	size_t n = (size_t)a->w * (size_t)a->h * 4;
	AVFrame *f;
	int r;

	if (fwrite(rgba, 1, n, g->frames) != n) {
		int e = errno;

		return lb_error_set(err, errno_code(e), NULL,
				    "%s: cannot keep frame %d in the temporary file: %s",
				    a->path, a->count, LB_STRERROR(e));
	}
	f = rgba_frame(a, rgba, a->count);
	if (f == NULL)
		return lb_error_nomem(err, "gif frame");
	lb_av_log_clear();
	r = av_buffersrc_add_frame(g->gen_in, f);
	av_frame_free(&f);
	return r < 0 ? lb_av_error(err, r, a->path, "gif: palette") : 0;
}

/* The use graph: frames -> paletteuse(palette) -> PAL8 frames. */
typedef struct use_graph {
	AVFilterGraph *g;
	AVFilterContext *in, *pal, *out;
} use_graph;

static int
use_open(use_graph *u, const lb_anim *a, const gif_out *g, AVFrame *palette,
	 lb_error *err)
{
	AVFilterContext *pu;
	int r;

	u->g = avfilter_graph_alloc();
	if (u->g == NULL)
		return lb_error_nomem(err, "gif palette");
	if (add_source(u->g, &u->in, "in", a->w, a->h, AV_PIX_FMT_RGBA, g->tb,
		       a->path, err) < 0 ||
	    add_source(u->g, &u->pal, "pal", palette->width, palette->height,
		       (enum AVPixelFormat)palette->format, g->tb, a->path,
		       err) < 0)
		return -1;
	r = avfilter_graph_create_filter(&u->out,
					 avfilter_get_by_name("buffersink"),
					 "out", NULL, NULL, u->g);
	if (r < 0)
		return lb_av_error(err, r, a->path, "gif: palette filter");
	if (chain(u->g, u->in, 0, "paletteuse",
		  "dither=sierra2_4a:alpha_threshold=128", &pu, u->out,
		  a->path, err) < 0)
		return -1;
	r = avfilter_link(u->pal, 0, pu, 1);
	if (r >= 0)
		r = avfilter_graph_config(u->g, NULL);
	if (r >= 0) {
		palette->pts = 0;
		r = av_buffersrc_add_frame_flags(u->pal, palette,
						 AV_BUFFERSRC_FLAG_KEEP_REF);
	}
	if (r >= 0)
		r = av_buffersrc_add_frame(u->pal, NULL);	/* one palette */
	return r < 0 ? lb_av_error(err, r, a->path, "gif: palette filter") : 0;
}

/* Encode every PAL8 frame the use graph has ready. */
static int
use_drain(use_graph *u, lb_av_out *o, AVFrame *tmp, lb_error *err)
{
	for (;;) {
		int r = av_buffersink_get_frame(u->out, tmp);

		if (r == AVERROR(EAGAIN) || r == AVERROR_EOF)
			return 0;
		if (r < 0)
			return lb_av_error(err, r, o->path, "gif: palette");
		r = lb_av_out_send(o, tmp, err);
		av_frame_unref(tmp);
		if (r < 0)
			return -1;
	}
}

static int
gif_finish(lb_anim *a, lb_error *err)
{
	gif_out *g = a->impl;
	size_t n = (size_t)a->w * (size_t)a->h * 4;
	AVFrame *palette = av_frame_alloc(), *tmp = av_frame_alloc();
	use_graph u = { 0 };
	lb_av_out o = { 0 };
	lb_av_spec s;
	int rc = -1, r;
	int64_t last;

	if (palette == NULL || tmp == NULL) {
		lb_error_nomem(err, "gif palette");
		goto out;
	}
	lb_av_log_clear();
	r = av_buffersrc_add_frame(g->gen_in, NULL);
	if (r >= 0)
		r = av_buffersink_get_frame(g->gen_out, palette);
	if (r < 0) {
		lb_av_error(err, r, a->path, "gif: making the palette");
		goto out;
	}
	if (use_open(&u, a, g, palette, err) < 0)
		goto out;

	memset(&s, 0, sizeof s);
	s.muxer = "gif";
	s.encoder = "gif";
	s.w = a->w;
	s.h = a->h;
	s.pix_fmt = AV_PIX_FMT_PAL8;
	s.time_base = g->tb;
	s.framerate = av_inv_q(g->tb);
	s.threads = 1;
	/* GIF counts repeats after the first play; 1 play = no loop block */
	av_dict_set_int(&s.mux_opts, "loop", a->opts.loop == 0 ? 0 :
			a->opts.loop == 1 ? -1 : a->opts.loop - 1, 0);
	/* the last frame's delay, in hundredths, so the delays add up */
	last = (int64_t)llround(a->count * 100.0 / a->opts.fps) -
	       (int64_t)llround((a->count - 1) * 100.0 / a->opts.fps);
	av_dict_set_int(&s.mux_opts, "final_delay", last, 0);
	if (lb_av_out_open(&o, a->path, &s, err) < 0)
		goto out;

	rewind(g->frames);
	for (int i = 0; i < a->count; i++) {
		AVFrame *f;

		if (fread(a->rgba, 1, n, g->frames) != n) {
			lb_error_set(err, LB_EIO, NULL,
				     "%s: cannot read frame %d back from the temporary file",
				     a->path, i);
			goto out;
		}
		f = rgba_frame(a, a->rgba, i);
		if (f == NULL) {
			lb_error_nomem(err, "gif frame");
			goto out;
		}
		lb_av_log_clear();
		r = av_buffersrc_add_frame(u.in, f);
		av_frame_free(&f);
		if (r < 0) {
			lb_av_error(err, r, a->path, "gif: palette");
			goto out;
		}
		if (use_drain(&u, &o, tmp, err) < 0)
			goto out;
	}
	r = av_buffersrc_add_frame(u.in, NULL);
	if (r < 0) {
		lb_av_error(err, r, a->path, "gif: palette");
		goto out;
	}
	if (use_drain(&u, &o, tmp, err) < 0 || lb_av_out_finish(&o, err) < 0)
		goto out;
	rc = 0;
out:
	lb_av_out_free(&o);
	avfilter_graph_free(&u.g);
	av_frame_free(&palette);
	av_frame_free(&tmp);
	return rc;
}

static void
gif_free(lb_anim *a)
{
	gif_out *g = a->impl;

	if (g == NULL)
		return;
	if (g->frames != NULL)
		fclose(g->frames);
	avfilter_graph_free(&g->gen);
	free(g);
	a->impl = NULL;
}

const lb_anim_backend lb_anim_gif_backend = {
	gif_open, gif_add, gif_finish, gif_free
};
