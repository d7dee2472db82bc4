/* `litblit encode DIR -o OUT`: the frames of one layer in a folder (the
 * CLI's frame_NNNN.png or <layer>_NNNN.png names, e.g. a farm's output) in
 * number order into an animation; and the writing it shares with `render
 * --animation`. The fps is --fps, else the job's when DIR holds job.json
 * (a --dump-job output), else the one DIR/litblit.json records (the
 * manifest `litblit render` writes), else 24. */
#include "cli/encode.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>
#ifdef __linux__
#include <sys/prctl.h>
#endif

#include "cli/cli.h"
#include "cli/inputs.h"
#include "cli/parse.h"
#include "cli/report.h"
#include "core/spec.h"
#include "io/file.h"
#include "io/job.h"
#include "io/manifest.h"
#include "io/png.h"

static int
status_of(const lb_error *err)
{
	return err->code == LB_EINVAL || err->code == LB_EFORMAT ||
	       err->code == LB_ELIMIT ? LB_EXIT_USAGE : LB_EXIT_FAIL;
}

/* The writer names the temporary file it was given; the user knows
 * `out`: name that instead. */
static void
name_out(lb_error *err, const char *tmp, const char *out)
{
	char msg[LB_ERROR_MSG_MAX];
	const char *s = err->msg, *hit;
	size_t used = 0, tl;

	if (strstr(s, tmp) == NULL)
		return;
	tl = strlen(tmp);
	while ((hit = strstr(s, tmp)) != NULL && used < sizeof msg) {
		int r = snprintf(msg + used, sizeof msg - used, "%.*s%s",
				 (int)(hit - s), s, out);

		if (r < 0)
			return;
		used += (size_t)r;
		s = hit + tl;
	}
	if (used < sizeof msg)
		snprintf(msg + used, sizeof msg - used, "%s", s);
	memcpy(err->msg, msg, sizeof msg);
	err->msg[sizeof err->msg - 1] = '\0';
}

/* A frame file is read whole, as a regular file of at most this many
 * bytes (png_load.c's own bound). */
#define FRAME_FILE_MAX ((size_t)1 << 30)

/* Frame `path` decoded. Opened without following a symbolic link and
 * without waiting (O_NOFOLLOW | O_NONBLOCK), and read only when it is a
 * regular file within FRAME_FILE_MAX: a FIFO named like a frame would
 * hang the encode, a link to /dev/zero read without end. NULL with err
 * naming the path. */
static lb_image *
read_frame(const char *path, lb_png_info *info, lb_error *err)
{
	int fd = open(path, O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
	unsigned char *buf = NULL;
	lb_image *img = NULL;
	size_t len = 0;
	struct stat st;

	if (fd < 0) {
		if (errno == ELOOP)
			lb_error_set(err, LB_EINVAL, NULL,
				     "'%s' is a symbolic link: frames are read as regular files only, never through a link",
				     path);
		else
			lb_error_set(err, LB_EIO, NULL, "cannot open '%s': %s",
				     path, LB_STRERROR(errno));
		return NULL;
	}
	if (fstat(fd, &st) < 0) {
		lb_error_set(err, LB_EIO, NULL, "cannot stat '%s': %s", path,
			     LB_STRERROR(errno));
		goto done;
	}
	if (!S_ISREG(st.st_mode)) {
		lb_error_set(err, LB_EINVAL, NULL,
			     "'%s' is %s, not a regular file: frames are read as regular files only",
			     path, S_ISFIFO(st.st_mode) ? "a FIFO" :
			     S_ISCHR(st.st_mode) ? "a character device" :
			     S_ISDIR(st.st_mode) ? "a folder" :
			     S_ISSOCK(st.st_mode) ? "a socket" : "a special file");
		goto done;
	}
	if ((uintmax_t)st.st_size > FRAME_FILE_MAX) {
		lb_error_set(err, LB_ELIMIT, NULL,
			     "'%s' is %jd bytes, over the %zu bytes a frame may have",
			     path, (intmax_t)st.st_size, FRAME_FILE_MAX);
		goto done;
	}
	if ((buf = malloc((size_t)st.st_size + 1)) == NULL) {
		lb_error_nomem(err, path);
		goto done;
	}
	/* at most the size fstat saw: a file growing meanwhile is cut */
	while (len < (size_t)st.st_size) {
		ssize_t got = read(fd, buf + len, (size_t)st.st_size - len);

		if (got < 0 && errno == EINTR)
			continue;
		if (got < 0) {
			lb_error_set(err, LB_EIO, NULL, "cannot read '%s': %s",
				     path, LB_STRERROR(errno));
			goto done;
		}
		if (got == 0)
			break;
		len += (size_t)got;
	}
	img = lb_png_decode(buf, len, 0, info, err);
	if (img == NULL)
		lb_error_name_file(err, path, LB_PATH_BARE);
done:
	free(buf);
	close(fd);
	return img;
}

int
lb_cli_write_animation(char *const *paths, int n, const char *out,
		       const lb_anim_opts *o)
{
	lb_anim *a = NULL;
	char *tmp = NULL;
	lb_error err;
	int st = LB_EXIT_OK, w = 0, h = 0;

	lb_error_clear(&err);
	for (int i = 0; i < n; i++) {
		lb_png_info info;
		lb_image *img = read_frame(paths[i], &info, &err);
		lb_raster *r;
		int rc;

		if (img == NULL) {
			st = err.code == LB_ENOMEM ? LB_EXIT_FAIL : LB_EXIT_USAGE;
			goto fail;
		}
		if (a == NULL) {
			w = img->w;
			h = img->h;
			if (lb_file_temp_beside(out, &tmp, &err) < 0 ||
			    (a = lb_anim_open(tmp, w, h, o, &err)) == NULL) {
				lb_image_free(img);
				if (tmp != NULL && strstr(err.msg, tmp) == NULL)
					lb_error_prefix(&err, "%s: ", out);
				st = status_of(&err);
				goto fail;
			}
		} else if (img->w != w || img->h != h) {
			lb_error_set(&err, LB_EINVAL, NULL,
				     "'%s' is %dx%d, but '%s' is %dx%d: every frame of an animation has one size",
				     paths[i], img->w, img->h, paths[0], w, h);
			lb_image_free(img);
			st = LB_EXIT_USAGE;
			goto fail;
		}
		r = lb_raster_from_image(img, info.bit_depth > 8 ? 16 : 8, &err);
		lb_image_free(img);
		rc = r != NULL ? lb_anim_add(a, r, &err) : -1;
		lb_raster_free(r);
		if (rc < 0) {
			st = status_of(&err);
			goto fail;
		}
	}
	if (a == NULL) {
		lb_error_set(&err, LB_EINVAL, NULL, "%s: no frames to encode", out);
		st = LB_EXIT_USAGE;
		goto fail;
	}
	if (lb_anim_close(a, &err) < 0) {
		a = NULL;
		st = status_of(&err);
		goto fail;
	}
	a = NULL;
	if (lb_file_commit(tmp, out, &err) < 0) {
		free(tmp);
		lb_cli_err("%s", err.msg);
		return LB_EXIT_FAIL;
	}
	free(tmp);
	printf("litblit: %d frame%s, %dx%d at %g fps -> '%s' (%s)\n", n,
	       n == 1 ? "" : "s", w, h, o->fps, out,
	       lb_anim_format_name(o->format));
	return fflush(stdout) == 0 ? LB_EXIT_OK : LB_EXIT_FAIL;
fail:
	lb_anim_abort(a);
	if (tmp != NULL) {
		name_out(&err, tmp, out);
		unlink(tmp);
	}
	free(tmp);
	lb_cli_err("%s", err.msg);
	return st;
}

/* One frame file found in the folder. */
typedef struct found {
	long num;
	char *name;
} found;

static int
by_num(const void *pa, const void *pb)
{
	const found *a = pa, *b = pb;

	return a->num < b->num ? -1 : a->num > b->num;
}

/* When `name` is STEM_DIGITS.png, its number (at most 9 digits); else -1. */
static long
frame_number(const char *name, const char *stem)
{
	size_t sl = strlen(stem), nl = strlen(name), digits;
	long v = 0;

	if (nl < sl + 6 || strncmp(name, stem, sl) != 0 || name[sl] != '_' ||
	    strcmp(name + nl - 4, ".png") != 0)
		return -1;
	digits = nl - 4 - (sl + 1);
	if (digits < 1 || digits > 9)
		return -1;
	for (size_t i = sl + 1; i < nl - 4; i++) {
		if (name[i] < '0' || name[i] > '9')
			return -1;
		v = v * 10 + (name[i] - '0');
	}
	return v;
}

static void
free_found(found *f, int n)
{
	for (int i = 0; i < n; i++)
		free(f[i].name);
	free(f);
}

/* The layer's frames in `dir`, sorted and checked to be consecutive, as
 * paths (*paths, *n, malloc'd). Prints the problem; returns
 * LB_CLI_CONTINUE or an exit status. */
static int
list_frames(const char *dir, lb_layer layer, char ***paths, int *n_out)
{
	const char *stem = layer == LB_LAYER_FINAL ? "frame" : lb_layer_name(layer);
	unsigned others = 0;
	found *f = NULL;
	int n = 0, cap = 0, st = LB_CLI_CONTINUE;
	struct dirent *e;
	char **p = NULL;
	DIR *d = opendir(dir);

	if (d == NULL) {
		lb_cli_err("encode: cannot read folder '%s': %s", dir,
			   LB_STRERROR(errno));
		return LB_EXIT_USAGE;
	}
	while ((e = readdir(d)) != NULL) {
		long num = frame_number(e->d_name, stem);

		if (num < 0) {
			for (int l = 0; l < LB_NLAYERS; l++)
				if (frame_number(e->d_name, l == LB_LAYER_FINAL ? "frame" :
						 lb_layer_name((lb_layer)l)) >= 0)
					others |= 1u << l;
			continue;
		}
		if (n == cap) {
			found *nf;

			cap = cap ? 2 * cap : 64;
			nf = cap <= (1 << 24) ? realloc(f, (size_t)cap * sizeof *f) : NULL;
			if (nf == NULL)
				goto nomem;
			f = nf;
		}
		f[n].num = num;
		f[n].name = strdup(e->d_name);
		if (f[n].name == NULL)
			goto nomem;
		n++;
	}
	closedir(d);
	d = NULL;
	if (n == 0) {
		char list[256] = "";
		size_t used = 0;

		for (int l = 0; l < LB_NLAYERS; l++)
			if (others & (1u << l)) {
				int r = snprintf(list + used, sizeof list - used, "%s%s",
						 used ? ", " : "",
						 lb_layer_name((lb_layer)l));

				if (r > 0 && (size_t)r < sizeof list - used)
					used += (size_t)r;
			}
		if (used > 0)
			lb_cli_err("encode: '%s' has no %s_NNNN.png frames (the %s layer); it has frames of: %s (pick one with --layer)",
				   dir, stem, lb_layer_name(layer), list);
		else
			lb_cli_err("encode: '%s' has no %s_NNNN.png frames (the %s layer)",
				   dir, stem, lb_layer_name(layer));
		st = LB_EXIT_USAGE;
		goto out;
	}
	qsort(f, (size_t)n, sizeof *f, by_num);
	for (int i = 1; i < n; i++) {
		if (f[i].num == f[i - 1].num) {
			lb_cli_err("encode: '%s' has frame %ld twice: '%s' and '%s'",
				   dir, f[i].num, f[i - 1].name, f[i].name);
			st = LB_EXIT_USAGE;
			goto out;
		}
		if (f[i].num != f[i - 1].num + 1) {
			int digits = (int)strlen(f[i - 1].name) - (int)strlen(stem) - 5;

			lb_cli_err("encode: '%s': frame %ld is missing (%s_%0*ld.png, between '%s' and '%s')",
				   dir, f[i - 1].num + 1, stem, digits,
				   f[i - 1].num + 1, f[i - 1].name, f[i].name);
			st = LB_EXIT_USAGE;
			goto out;
		}
	}
	p = calloc((size_t)n, sizeof *p);
	if (p == NULL)
		goto nomem;
	for (int i = 0; i < n; i++)
		if ((p[i] = lb_cli_path_join(dir, f[i].name)) == NULL)
			goto nomem;
	*paths = p;
	*n_out = n;
	p = NULL;
	goto out;
nomem:
	lb_cli_err("out of memory");
	st = LB_EXIT_FAIL;
out:
	if (d != NULL)
		closedir(d);
	if (p != NULL)
		for (int i = 0; i < n; i++)
			free(p[i]);
	free(p);
	free_found(f, n);
	return st;
}

/* The fps of `dir`'s job: of DIR/job.json when there is one (a document
 * put there on purpose: a --dump-job output), else the one the render
 * recorded in its manifest: into *fps, or left alone when there is
 * neither. Prints the problem; LB_CLI_CONTINUE or an exit status. */
static int
job_fps(const char *dir, double *fps)
{
	char *path = lb_cli_path_join(dir, "job.json");
	unsigned char *text = NULL;
	size_t len;
	lb_spec spec;
	lb_error err;
	int st = LB_CLI_CONTINUE;

	if (path == NULL) {
		lb_cli_err("out of memory");
		return LB_EXIT_FAIL;
	}
	lb_error_clear(&err);
	if (!lb_cli_file_exists(path)) {
		if (lb_manifest_fps(dir, fps, &err) < 0) {
			lb_cli_err("encode: %s (give --fps to not read it)",
				   err.msg);
			st = err.code == LB_ENOMEM ? LB_EXIT_FAIL : LB_EXIT_USAGE;
		}
		goto out;
	}
	if (lb_file_read(path, LB_JOB_MAX_BYTES, &text, &len, &err) < 0) {
		lb_cli_err("encode: %s (give --fps to not read it)", err.msg);
		st = LB_EXIT_USAGE;
		goto out;
	}
	if (lb_job_parse((const char *)text, len, &spec, 0, NULL, NULL, &err) < 0) {
		lb_cli_err("encode: %s: %s (give --fps to not read it)", path,
			   err.msg);
		st = LB_EXIT_USAGE;
		goto out;
	}
	*fps = spec.fps;
	lb_spec_free(&spec);
out:
	free(text);
	free(path);
	return st;
}

static void
encode_help(void)
{
	printf("Usage: litblit encode DIR -o OUT.{webp,mp4,webm,gif} [flags]\n"
	       "Turn a folder of frames (frame_NNNN.png, or <layer>_NNNN.png for another\n"
	       "layer, such as a render farm's output) into one animation, frames in\n"
	       "number order from the lowest present; a gap is an error.\n"
	       "\n"
	       "  -o, --out FILE         the animation; its extension picks the format:\n"
	       "                         .webp (animated WebP, lossless, with alpha),\n"
	       "                         .mp4 (H.264 on --background), .webm (VP9 with\n"
	       "                         alpha), .gif (one palette for all frames)\n"
	       "      --fps X            frames per second (default: the fps of DIR/job.json\n"
	       "                         when there is one, else the render's, which\n"
	       "                         DIR/litblit.json records, else 24; 0.1..240)\n"
	       "      --layer NAME       the layer's frames (default: final): final, base,\n"
	       "                         detail, clusters, labels, guidance\n"
	       "      --quality Q        0..100, higher is better: lossy WebP at Q, the\n"
	       "                         MP4/WebM CRF (default -1: lossless WebP, MP4 CRF 18,\n"
	       "                         WebM CRF 24; GIF ignores it)\n"
	       "      --background RRGGBB  colour the MP4, which has no alpha, is put on\n"
	       "                         (default: ffffff)\n"
	       "  -h, --help             show this help and exit\n");
}

/* LITBLIT_DIE_WITH=PID (litblitd sets it for the encodes it spawns): die
 * with that parent, even when it is killed with SIGKILL outside a
 * service manager that would take its children along. Linux's parent
 * death signal; getppid after setting it closes the race with a parent
 * that died before. */
static void
die_with_parent(void)
{
#ifdef __linux__
	const char *v = getenv("LITBLIT_DIE_WITH");
	char *end;
	long pid;

	if (v == NULL || *v == '\0')
		return;
	errno = 0;
	pid = strtol(v, &end, 10);
	if (errno != 0 || *end != '\0' || pid <= 1)
		return;
	if (prctl(PR_SET_PDEATHSIG, SIGKILL) < 0)
		return;
	if (getppid() != (pid_t)pid)
		_exit(LB_EXIT_FAIL);	/* it is gone already */
#endif
}

int
lb_cli_encode_main(int argc, char **argv)
{
	static const struct option opts[] = {
		{ "out", required_argument, NULL, 'o' },
		{ "fps", required_argument, NULL, 'f' },
		{ "layer", required_argument, NULL, 'l' },
		{ "quality", required_argument, NULL, 'q' },
		{ "background", required_argument, NULL, 'b' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 }
	};
	const char *out = NULL, *dir, *fps_arg = NULL;
	lb_layer layer = LB_LAYER_FINAL;
	lb_anim_opts o;
	char **paths = NULL;
	int n = 0, c, st;

	die_with_parent();
	lb_anim_opts_init(&o);
	optind = 1;
	opterr = 0;
	while ((c = getopt_long(argc, argv, ":o:h", opts, NULL)) != -1) {
		switch (c) {
		case 'o':
			out = optarg;
			break;
		case 'f':
			fps_arg = optarg;
			break;
		case 'l':
			if (lb_layer_parse(optarg, &layer) < 0) {
				char list[128];

				lb_enum_list(lb_enum_find("layers"), list,
					     sizeof list);
				lb_cli_err("--layer: unknown layer '%s' (%s)",
					   optarg, list);
				return LB_EXIT_USAGE;
			}
			break;
		case 'q':
			if (lb_cli_parse_quality("quality", optarg, &o.quality) !=
			    LB_CLI_CONTINUE)
				return LB_EXIT_USAGE;
			break;
		case 'b':
			if (lb_cli_parse_background("background", optarg,
						    o.background) != LB_CLI_CONTINUE)
				return LB_EXIT_USAGE;
			break;
		case 'h':
			encode_help();
			return LB_EXIT_OK;
		default:
			return lb_cli_bad_option("encode", c, argv);
		}
	}
	if (optind >= argc) {
		lb_cli_err("encode: the folder of frames is required (litblit encode DIR -o OUT)");
		return LB_EXIT_USAGE;
	}
	dir = argv[optind++];
	if (optind < argc) {
		lb_cli_err("encode: unexpected argument '%s' (one folder)",
			   argv[optind]);
		return LB_EXIT_USAGE;
	}
	if (out == NULL) {
		lb_cli_err("encode: -o FILE is required (.webp, .mp4, .webm or .gif)");
		return LB_EXIT_USAGE;
	}
	if (lb_cli_anim_format("out", out, &o) != LB_CLI_CONTINUE)
		return LB_EXIT_USAGE;
	if (fps_arg != NULL) {
		const lb_param_def *d = lb_param_find("fps");
		lb_spec spec;
		lb_error err;
		char *end;
		double v = strtod(fps_arg, &end);

		lb_spec_init(&spec);
		lb_error_clear(&err);
		if (fps_arg[0] == '\0' || *end != '\0') {
			lb_cli_err("--fps: '%s' is not a number", fps_arg);
			lb_spec_free(&spec);
			return LB_EXIT_USAGE;
		}
		if (d == NULL || lb_param_set(&spec, d, v, &err) < 0) {
			lb_cli_err("--%s", err.msg);	/* "fps: must be ..." */
			lb_spec_free(&spec);
			return LB_EXIT_USAGE;
		}
		o.fps = spec.fps;
		lb_spec_free(&spec);
	} else if ((st = job_fps(dir, &o.fps)) != LB_CLI_CONTINUE) {
		return st;
	}
	st = list_frames(dir, layer, &paths, &n);
	if (st != LB_CLI_CONTINUE)
		return st;
	st = lb_cli_write_animation(paths, n, out, &o);
	for (int i = 0; i < n; i++)
		free(paths[i]);
	free(paths);
	return st;
}
