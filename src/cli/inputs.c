/* Paths, sequence patterns and input decoding for the CLI. */
#include "cli/inputs.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <dirent.h>
#include <sys/stat.h>
#include <sys/types.h>

#include "core/inspect.h"
#include "core/spec.h"
#include "io/file.h"
#include "io/map.h"
#include "io/png.h"

/* Largest input file read whole just to look at its header. */
#define LB_CLI_MAX_FILE ((size_t)1 << 30)

char *
lb_cli_path_join(const char *dir, const char *name)
{
	size_t dl, nl;
	char *s;
	int sep;

	if (name[0] == '/' || dir == NULL || dir[0] == '\0' ||
	    strcmp(dir, ".") == 0)
		return strdup(name);
	dl = strlen(dir);
	nl = strlen(name);
	sep = dir[dl - 1] != '/';
	s = malloc(dl + (size_t)sep + nl + 1);
	if (s == NULL)
		return NULL;
	memcpy(s, dir, dl);
	if (sep)
		s[dl] = '/';
	memcpy(s + dl + sep, name, nl + 1);
	return s;
}

char *
lb_cli_dirname(const char *path)
{
	const char *slash = strrchr(path, '/');
	char *s;
	size_t n;

	if (slash == NULL)
		return strdup(".");
	n = slash == path ? 1 : (size_t)(slash - path);	/* "/x" -> "/" */
	s = malloc(n + 1);
	if (s == NULL)
		return NULL;
	memcpy(s, path, n);
	s[n] = '\0';
	return s;
}

int
lb_cli_resolve_path(void *ctx, const char *field, const char *ref, char **out,
		    lb_error *err)
{
	char *p;

	if (ref[0] == '\0')
		return lb_error_set(err, LB_EINVAL, field,
				    "%s: must be a file path, not empty", field);
	p = lb_cli_path_join((const char *)ctx, ref);
	if (p == NULL)
		return lb_error_nomem(err, "path");
	*out = p;
	return 0;
}

/* A parsed sequence pattern: prefix, one integer field, suffix ("%%"
 * already turned into "%"). */
typedef struct pattern {
	char *prefix, *suffix;
	int zero, width;
} pattern;

static void
pattern_free(pattern *p)
{
	free(p->prefix);
	free(p->suffix);
}

/* Copy s[0..n) turning "%%" into "%". */
static char *
unescape(const char *s, size_t n)
{
	char *o = malloc(n + 1);
	size_t j = 0;

	if (o == NULL)
		return NULL;
	for (size_t i = 0; i < n; i++) {
		o[j++] = s[i];
		if (s[i] == '%' && i + 1 < n && s[i + 1] == '%')
			i++;
	}
	o[j] = '\0';
	return o;
}

/* Find the one conversion; returns 1 and fills p (when non-NULL), 0 when s
 * is no pattern, -1 when out of memory. */
static int
pattern_parse(const char *s, pattern *p)
{
	size_t start = 0, end = 0;
	int found = 0, zero = 0, width = 0;

	for (size_t i = 0; s[i] != '\0'; i++) {
		size_t j;
		int z = 0, wd = 0;

		if (s[i] != '%')
			continue;
		if (s[i + 1] == '%') {
			i++;
			continue;
		}
		j = i + 1;
		if (s[j] == '0') {
			z = 1;
			j++;
		}
		while (s[j] >= '0' && s[j] <= '9' && wd < 100)
			wd = wd * 10 + (s[j++] - '0');
		if (wd > 9 || (s[j] != 'd' && s[j] != 'i' && s[j] != 'u'))
			return 0;	/* a stray '%': a plain file name */
		if (found)
			return 0;	/* two numbers: not a sequence we know */
		found = 1;
		start = i;
		end = j + 1;
		zero = z;
		width = wd;
		i = j;
	}
	if (!found)
		return 0;
	if (p == NULL)
		return 1;
	p->zero = zero;
	p->width = width;
	p->prefix = unescape(s, start);
	p->suffix = unescape(s + end, strlen(s + end));
	if (p->prefix == NULL || p->suffix == NULL) {
		pattern_free(p);
		return -1;
	}
	return 1;
}

static char *
pattern_name(const pattern *p, int i)
{
	size_t n = strlen(p->prefix) + strlen(p->suffix) + 24;
	char *s = malloc(n);
	int r;

	if (s == NULL)
		return NULL;
	if (p->zero)
		r = snprintf(s, n, "%s%0*d%s", p->prefix, p->width, i, p->suffix);
	else
		r = snprintf(s, n, "%s%*d%s", p->prefix, p->width, i, p->suffix);
	if (r < 0 || (size_t)r >= n) {
		free(s);
		return NULL;
	}
	return s;
}

int
lb_cli_is_pattern(const char *s)
{
	return pattern_parse(s, NULL) == 1;
}

int
lb_cli_file_exists(const char *path)
{
	struct stat st;

	return stat(path, &st) == 0 && !S_ISDIR(st.st_mode);
}

/* The lowest number i for which the folder of p holds p's name of i (the
 * way Blender numbers a render from the scene's first frame, e.g. 0101);
 * -1 when none does. */
static long
lowest_present(const pattern *p)
{
	const char *slash = strrchr(p->prefix, '/');
	const char *base = slash ? slash + 1 : p->prefix;
	size_t nb = strlen(base), ns = strlen(p->suffix);
	char *dir = slash ? strndup(p->prefix, (size_t)(slash - p->prefix) + 1)
			  : strdup(".");
	DIR *d = dir ? opendir(dir) : NULL;
	struct dirent *e;
	long best = -1;

	while (d != NULL && (e = readdir(d)) != NULL) {
		size_t n = strlen(e->d_name), k;
		long v = 0;

		if (n <= nb + ns || strncmp(e->d_name, base, nb) != 0 ||
		    strcmp(e->d_name + n - ns, p->suffix) != 0)
			continue;
		for (k = nb; k < n - ns && e->d_name[k] >= '0' &&
		     e->d_name[k] <= '9' && v < 100000000; k++)
			v = v * 10 + (e->d_name[k] - '0');
		if (k != n - ns || v >= 100000000)
			continue;
		if (best < 0 || v < best)
			best = v;
	}
	if (d != NULL)
		closedir(d);
	free(dir);
	return best;
}

int
lb_cli_expand_pattern(const char *pat, char ***names, int *n, lb_error *err)
{
	pattern p = { NULL, NULL, 0, 0 };
	char **list = NULL;
	char *name = NULL;
	int count = 0, cap = 0, first;

	switch (pattern_parse(pat, &p)) {
	case 0:
		return lb_error_set(err, LB_EINVAL, "normals",
				    "'%s' is not a sequence pattern (one %%d, e.g. golem.%%03d.png)",
				    pat);
	case -1:
		return lb_error_nomem(err, "pattern");
	default:
		break;
	}
	for (first = 0; first <= 1; first++) {
		name = pattern_name(&p, first);
		if (name == NULL)
			goto nomem;
		if (lb_cli_file_exists(name))
			break;
		free(name);
		name = NULL;
	}
	if (name == NULL && (first = (int)lowest_present(&p)) >= 0) {
		name = pattern_name(&p, first);
		if (name == NULL)
			goto nomem;
		if (!lb_cli_file_exists(name)) {	/* other padding */
			free(name);
			name = NULL;
		}
	}
	if (name == NULL) {
		char *n0 = pattern_name(&p, 0), *n1 = pattern_name(&p, 1);

		lb_error_set(err, LB_EINVAL, "normals",
			     "'%s': no file '%s' or '%s'", pat,
			     n0 ? n0 : "?", n1 ? n1 : "?");
		free(n0);
		free(n1);
		pattern_free(&p);
		return -1;
	}
	for (int i = first; name != NULL; i++) {
		if (count == LB_MAX_NORMALS) {
			free(name);
			break;
		}
		if (count == cap) {
			int nc = cap ? cap * 2 : 64;
			char **nl = realloc(list, (size_t)nc * sizeof *nl);

			if (nl == NULL)
				goto nomem;
			list = nl;
			cap = nc;
		}
		list[count++] = name;
		name = pattern_name(&p, i + 1);
		if (name == NULL)
			goto nomem;
		if (!lb_cli_file_exists(name)) {
			free(name);
			name = NULL;
		}
	}
	pattern_free(&p);
	*names = list;
	*n = count;
	return 0;
nomem:
	free(name);
	for (int i = 0; i < count; i++)
		free(list[i]);
	free(list);
	pattern_free(&p);
	return lb_error_nomem(err, "sequence file names");
}

int
lb_cli_map_size(const char *path, const char *layer, int *w, int *h,
		lb_error *err)
{
	unsigned char *buf = NULL;
	size_t len = 0;
	int rc;

	if (lb_file_read(path, LB_CLI_MAX_FILE, &buf, &len, err) < 0)
		return -1;
	rc = lb_map_probe(buf, len, 0, layer, w, h, err);
	free(buf);
	if (rc < 0)
		lb_error_name_file(err, path, LB_PATH_QUOTED);
	return rc;
}

/* The size of a map from the first MiB of its file (a header is small),
 * the whole file when that is not enough; err names the file. */
#define HEAD_BYTES ((size_t)1 << 20)

static int
header_size(const char *path, const char *layer, int *w, int *h,
	    lb_error *err)
{
	unsigned char *buf = malloc(HEAD_BYTES);
	FILE *f = buf != NULL ? fopen(path, "rb") : NULL;
	size_t got = 0;
	int rc = -1;

	if (f != NULL) {
		got = fread(buf, 1, HEAD_BYTES, f);
		fclose(f);
		rc = lb_map_probe(buf, got, 0, layer, w, h, NULL);
	}
	free(buf);
	if (rc == 0)
		return 0;
	return lb_cli_map_size(path, layer, w, h, err);	/* its error */
}

int
lb_cli_check_sizes(const lb_spec *spec, int first, int last, lb_error *err)
{
	int ref = lb_cli_file_exists(spec->normals[0]) ? 0 : first;
	int rw, rh, w, h;

	if (spec->n_normals < 2)
		return 0;
	if (header_size(spec->normals[ref], spec->layer, &rw, &rh, err) < 0)
		return -1;
	for (int i = first; i <= last && i < spec->n_normals; i++) {
		char field[32];

		if (i == ref)
			continue;
		if (header_size(spec->normals[i], spec->layer, &w, &h, err) < 0)
			return -1;
		if (w == rw && h == rh)
			continue;
		snprintf(field, sizeof field, "normals[%d]", i);
		return lb_error_set(err, LB_EINVAL, field,
				    "normals[%d]: '%s' is %dx%d, but normals[%d] ('%s') is %dx%d: the maps of a sequence must share one size",
				    i, spec->normals[i], w, h, ref,
				    spec->normals[ref], rw, rh);
	}
	return 0;
}

/* Each line of text as "litblit: warning: PATH: line" (lb_cli_err's
 * format; this file is also linked without cli/main.c, by fuzz_job). */
static void
print_warnings(const char *path, char *text)
{
	char *line, *next;

	for (line = text; line != NULL && *line != '\0'; line = next) {
		next = strchr(line, '\n');
		if (next != NULL)
			*next++ = '\0';
		fflush(stdout);
		fprintf(stderr, "litblit: warning: %s: %s\n", path, line);
	}
}

void
lb_cli_warn_inputs(const lb_spec *spec, const lb_image *ex, int map,
		   const lb_guide *g)
{
	char text[LB_INSPECT_WARNINGS_MAX];

	/* the lit sphere's checks (square, a disc) are no use for a painting
	 * that brings its own normals */
	if (ex != NULL && spec->exemplar_normals == NULL &&
	    lb_inspect_exemplar_warnings(ex, text, sizeof text) > 0)
		print_warnings(spec->exemplar, text);
	if (g != NULL && lb_inspect_map_warnings(g, text, sizeof text) > 0)
		print_warnings(spec->normals[map], text);
}

lb_guide *
lb_cli_load_exemplar_normals(const lb_spec *spec, lb_error *err)
{
	return lb_map_read_exemplar_guide(spec->exemplar_normals, 0, spec, err);
}

void
lb_cli_warn_exemplar_normals(const lb_spec *spec, const lb_guide *exn)
{
	char text[LB_INSPECT_WARNINGS_MAX], path[LB_ERROR_MSG_MAX];
	int r;

	if (exn == NULL ||
	    lb_map_exemplar_warnings(exn, spec, text, sizeof text) == 0)
		return;
	r = snprintf(path, sizeof path, "exemplar_normals: %s",
		     spec->exemplar_normals);
	if (r < 0 || (size_t)r >= sizeof path)
		snprintf(path, sizeof path, "exemplar_normals");
	print_warnings(path, text);
}

void
lb_cli_exemplar_normals_error(const lb_spec *spec, lb_error *err)
{
	if (err->field_id != LB_FIELD_ID(exemplar_normals) ||
	    err->field[0] != '\0' || spec->exemplar_normals == NULL)
		return;
	lb_error_name_file(err, spec->exemplar_normals, LB_PATH_BARE);
	lb_error_prefix(err, "exemplar_normals: ");
	snprintf(err->field, sizeof err->field, "exemplar_normals");
}

lb_image *
lb_cli_load_exemplar(const char *path, lb_error *err)
{
	return lb_png_read_file(path, 0, NULL, err);
}

lb_guide *
lb_cli_load_map(const lb_spec *spec, int map, lb_error *err)
{
	return lb_cli_load_map_threads(spec, map, 1, err);
}

lb_guide *
lb_cli_load_map_threads(const lb_spec *spec, int map, int threads,
			lb_error *err)
{
	const char *path = spec->normals[map];
	lb_guide *g = lb_map_read_guide_threads(path, 0, spec, map, threads, err);
	lb_image *pos;

	if (g == NULL)
		return NULL;
	if (map < spec->n_position) {
		pos = lb_map_read_position(spec->position[map], 0, err);
		if (pos == NULL) {
			lb_guide_free(g);
			g = NULL;
		} else if (lb_guide_set_position(g, pos, err) < 0) {
			lb_error_name_file(err, spec->position[map], LB_PATH_QUOTED);
			lb_guide_free(g);
			g = NULL;
		}
		lb_image_free(pos);
	}
	return g;
}

