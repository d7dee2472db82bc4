/* Animation exports in a job's folder: files the litblit CLI writes (by
 * its own temporary name and rename, so a file present is complete),
 * counted against the budget once in place, the oldest removed when a job
 * has too many. */
#include <config.h>

#include "server/store/store.h"
#include "server/store/store_int.h"

#include <dirent.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

void
lbd_store_export_added(lbd_store *s, const char *path)
{
	struct stat st;

	if (stat(path, &st) == 0 && S_ISREG(st.st_mode))
		lbd_store_count(s, (uint64_t)st.st_size);
}

typedef struct export_file {
	char name[64];
	struct timespec mtime;
	off_t size;
} export_file;

static int
older_first(const void *pa, const void *pb)
{
	const export_file *a = pa, *b = pb;

	if (a->mtime.tv_sec != b->mtime.tv_sec)
		return a->mtime.tv_sec < b->mtime.tv_sec ? -1 : 1;
	if (a->mtime.tv_nsec != b->mtime.tv_nsec)
		return a->mtime.tv_nsec < b->mtime.tv_nsec ? -1 : 1;
	return strcmp(a->name, b->name);
}

int
lbd_store_export_trim(lbd_store *s, const char *id, int keep)
{
	char dir[PATH_MAX], path[PATH_MAX];
	export_file *f = NULL;
	size_t n = 0, cap = 0;
	struct dirent *de;
	int removed = 0;
	DIR *d;

	if (!lbd_store_job_id_valid(id) ||
	    lbd_store_fmt_path(dir, sizeof dir, "%s/%s", s->jobs, id) < 0 ||
	    (d = opendir(dir)) == NULL)
		return 0;
	while ((de = readdir(d)) != NULL) {
		struct stat st;

		if (strncmp(de->d_name, LBD_EXPORT_PREFIX,
			    strlen(LBD_EXPORT_PREFIX)) != 0 ||
		    strlen(de->d_name) >= sizeof f->name ||
		    fstatat(dirfd(d), de->d_name, &st, AT_SYMLINK_NOFOLLOW) < 0 ||
		    !S_ISREG(st.st_mode))
			continue;
		if (n == cap) {
			size_t nc = cap ? 2 * cap : 16;
			export_file *nf = nc <= 4096 ?
				realloc(f, nc * sizeof *f) : NULL;

			if (nf == NULL)
				break;	/* trims what it has seen */
			f = nf;
			cap = nc;
		}
		memcpy(f[n].name, de->d_name, strlen(de->d_name) + 1);
		f[n].mtime = st.st_mtim;
		f[n].size = st.st_size;
		n++;
	}
	closedir(d);
	if (n > 1)
		qsort(f, n, sizeof *f, older_first);
	for (size_t i = 0; keep >= 0 && n > (size_t)keep && i < n - (size_t)keep; i++)
		if (lbd_store_fmt_path(path, sizeof path, "%s/%s", dir,
				       f[i].name) == 0 && unlink(path) == 0) {
			lbd_store_uncount(s, (uint64_t)f[i].size);
			removed++;
		}
	free(f);
	return removed;
}

void
lbd_store_export_census(lbd_store *s, const char *id, int min_age_s,
			int *n, int *old)
{
	char dir[PATH_MAX];
	struct dirent *de;
	struct timespec now;
	DIR *d;

	*n = *old = 0;
	if (!lbd_store_job_id_valid(id) ||
	    lbd_store_fmt_path(dir, sizeof dir, "%s/%s", s->jobs, id) < 0 ||
	    (d = opendir(dir)) == NULL)
		return;
	clock_gettime(CLOCK_REALTIME, &now);
	while ((de = readdir(d)) != NULL) {
		struct stat st;

		if (strncmp(de->d_name, LBD_EXPORT_PREFIX,
			    strlen(LBD_EXPORT_PREFIX)) != 0 ||
		    fstatat(dirfd(d), de->d_name, &st, AT_SYMLINK_NOFOLLOW) < 0 ||
		    !S_ISREG(st.st_mode))
			continue;
		(*n)++;
		if (now.tv_sec - st.st_mtim.tv_sec > min_age_s)
			(*old)++;
	}
	closedir(d);
}

int
lbd_store_export_abandoned(lbd_store *s, const char *id, const char *name)
{
	char dir[PATH_MAX], prefix[80];
	struct dirent *de;
	size_t pl;
	int removed = 0;
	DIR *d;

	if (!lbd_store_job_id_valid(id) ||
	    lbd_store_fmt_path(dir, sizeof dir, "%s/%s", s->jobs, id) < 0 ||
	    lbd_store_fmt_path(prefix, sizeof prefix, ".%s.", name) < 0 ||
	    (d = opendir(dir)) == NULL)
		return 0;
	pl = strlen(prefix);
	while ((de = readdir(d)) != NULL)
		/* lb_file_temp_beside's ".<name>.XXXXXX", never counted */
		if (strncmp(de->d_name, prefix, pl) == 0 &&
		    strlen(de->d_name) == pl + 6 &&
		    unlinkat(dirfd(d), de->d_name, 0) == 0)
			removed++;
	closedir(d);
	return removed;
}
