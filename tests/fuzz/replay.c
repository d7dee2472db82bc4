/* A main() for the fuzz_* targets when they are built without libFuzzer:
 * runs LLVMFuzzerTestOneInput once on every file named on the command line
 * or found (not recursively) in a folder named there, one line per file,
 * then a summary. A broken invariant aborts the process, so the last
 * "running" line names the input. Exit 0, or 1 when nothing could be read
 * (a missing corpus must not pass as an empty one). */
#include <config.h>

#include "fuzz.h"

#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* Corpus files are small; a larger file is an error, not an input. */
#define REPLAY_MAX_BYTES ((size_t)16 << 20)

static int
cmp_names(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Read a whole file; NULL with a message on stderr. */
static unsigned char *
read_all(const char *path, size_t *len)
{
	FILE *f = fopen(path, "rb");
	unsigned char *buf = NULL;
	size_t cap = 0, n = 0;

	if (f == NULL) {
		fprintf(stderr, "replay: %s: %s\n", path, strerror(errno));
		return NULL;
	}
	for (;;) {
		size_t got;

		if (n == cap) {
			unsigned char *p;

			if (cap >= REPLAY_MAX_BYTES) {
				fprintf(stderr, "replay: %s: larger than %zu bytes\n",
					path, REPLAY_MAX_BYTES);
				goto fail;
			}
			cap = cap ? cap * 2 : 4096;
			p = realloc(buf, cap);
			if (p == NULL) {
				fprintf(stderr, "replay: %s: out of memory\n", path);
				goto fail;
			}
			buf = p;
		}
		got = fread(buf + n, 1, cap - n, f);
		n += got;
		if (got == 0)
			break;
	}
	if (ferror(f)) {
		fprintf(stderr, "replay: %s: read error\n", path);
		goto fail;
	}
	fclose(f);
	*len = n;
	return buf;
fail:
	fclose(f);
	free(buf);
	return NULL;
}

static int
run_file(const char *path)
{
	unsigned char *buf;
	size_t len = 0;

	printf("running %s\n", path);
	fflush(stdout);
	buf = read_all(path, &len);
	if (buf == NULL)
		return -1;
	/* libFuzzer never passes NULL; an empty input is a 0-byte buffer */
	LLVMFuzzerTestOneInput(buf, len);
	free(buf);
	printf("ok %s (%zu bytes)\n", path, len);
	fflush(stdout);
	return 0;
}

/* Every regular file of a folder, in name order (a stable replay). */
static int
run_dir(const char *dir, int *ran, int *failed)
{
	DIR *d = opendir(dir);
	struct dirent *de;
	char **names = NULL;
	size_t n = 0, cap = 0;

	if (d == NULL) {
		fprintf(stderr, "replay: %s: %s\n", dir, strerror(errno));
		return -1;
	}
	while ((de = readdir(d)) != NULL) {
		char path[PATH_MAX];
		struct stat st;

		if (de->d_name[0] == '.')
			continue;
		if (snprintf(path, sizeof path, "%s/%s", dir, de->d_name) >=
		    (int)sizeof path || stat(path, &st) != 0 ||
		    !S_ISREG(st.st_mode))
			continue;
		if (n == cap) {
			char **p;

			cap = cap ? cap * 2 : 64;
			p = realloc(names, cap * sizeof *names);
			if (p == NULL)
				break;
			names = p;
		}
		if ((names[n] = strdup(path)) == NULL)
			break;
		n++;
	}
	closedir(d);
	if (n > 0)
		qsort(names, n, sizeof *names, cmp_names);
	for (size_t i = 0; i < n; i++) {
		if (run_file(names[i]) == 0)
			(*ran)++;
		else
			(*failed)++;
		free(names[i]);
	}
	free(names);
	return 0;
}

int
main(int argc, char **argv)
{
	int ran = 0, failed = 0;

	if (argc < 2) {
		fprintf(stderr, "Usage: %s FILE|DIR...\n"
			"Runs the fuzz target once on each file (the corpus replay of make check).\n",
			argv[0]);
		return 2;
	}
	if (LLVMFuzzerInitialize != NULL)
		LLVMFuzzerInitialize(&argc, &argv);
	for (int i = 1; i < argc; i++) {
		struct stat st;

		if (stat(argv[i], &st) == 0 && S_ISDIR(st.st_mode)) {
			if (run_dir(argv[i], &ran, &failed) != 0)
				failed++;
		} else if (run_file(argv[i]) == 0) {
			ran++;
		} else {
			failed++;
		}
	}
	printf("%s: %d inputs run, %d unreadable\n", argv[0], ran, failed);
	return failed > 0 || ran == 0 ? 1 : 0;
}
