/* The state dir's garbage collection: temporary files a crash left in
 * job folders, and assets no job refers to any more (store_refs.c). */
#include <config.h>

#include "server/store/store.h"
#include "server/store/store_int.h"
#include "server/store/store_owner.h"
#include "server/store/store_refs.h"

#include <dirent.h>
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* Temporary files in one job folder: see lbd_store_sweep_job_temps. */
static int
sweep_temps(lbd_store *s, const char *dir, time_t now, int min_age_s)
{
	DIR *d = opendir(dir);
	struct dirent *de;
	int removed = 0;

	if (d == NULL)
		return 0;
	while ((de = readdir(d)) != NULL) {
		const char *name = de->d_name;
		size_t len = strlen(name);
		char p[PATH_MAX];
		struct stat st;

		/* lb_file_write_atomic's names: ".<file>.XXXXXX" */
		if (name[0] != '.' || len < 9 || name[len - 7] != '.' ||
		    lbd_store_fmt_path(p, sizeof p, "%s/%s", dir, name) < 0 ||
		    lstat(p, &st) < 0 || !S_ISREG(st.st_mode) ||
		    /* 0: any age (a file's time may be a tick ahead of now) */
		    (min_age_s > 0 && now - st.st_mtime < min_age_s))
			continue;
		if (unlink(p) == 0) {
			lbd_store_uncount(s, (uint64_t)st.st_size);
			removed++;
		}
	}
	closedir(d);
	return removed;
}

int
lbd_store_sweep_job_temps(lbd_store *s, int min_age_s)
{
	DIR *d = opendir(s->jobs);
	struct dirent *de;
	time_t now = time(NULL);
	int removed = 0;

	if (d == NULL)
		return 0;
	while ((de = readdir(d)) != NULL) {
		char p[PATH_MAX];

		if (!lbd_store_job_id_valid(de->d_name) ||
		    lbd_store_fmt_path(p, sizeof p, "%s/%s", s->jobs, de->d_name) < 0)
			continue;
		removed += sweep_temps(s, p, now, min_age_s);
	}
	closedir(d);
	return removed;
}

int
lbd_store_gc_assets(lbd_store *s, int min_age_s)
{
	char **refs = NULL;
	size_t nrefs = 0;
	struct dirent *de;
	time_t now = time(NULL), age;
	int removed = 0;
	DIR *d;

	if (lbd_store_refs(s, &refs, &nrefs) < 0)
		return 0;
	d = opendir(s->assets);
	if (d == NULL) {
		lbd_store_refs_free(refs, nrefs);
		return 0;
	}
	while ((de = readdir(d)) != NULL) {
		const char *name = de->d_name;
		char hex[HEX_LEN + 1], p[PATH_MAX];
		const char *key = hex;
		struct stat st;
		int temp = name[0] == '.' && strcmp(name, ".") != 0 &&
			   strcmp(name, "..") != 0;

		if (!temp && !(strlen(name) == HEX_LEN + 4 &&
			       lbd_store_hex_ok(name, HEX_LEN) &&
			       strcmp(name + HEX_LEN, ".png") == 0))
			continue;
		if (lbd_store_fmt_path(p, sizeof p, "%s/%s", s->assets, name) < 0 ||
		    lstat(p, &st) < 0 || !S_ISREG(st.st_mode))
			continue;
		/* time(NULL) may trail the file system's clock by a tick
		 * across a second: a file "from the future" is age 0 */
		age = now > st.st_mtime ? now - st.st_mtime : 0;
		if (temp) {
			if (age >= STALE_TEMP_S && age >= min_age_s && unlink(p) == 0)
				lbd_store_uncount(s, (uint64_t)st.st_size);
			continue;
		}
		if (age < min_age_s)
			continue;
		memcpy(hex, name, HEX_LEN);
		hex[HEX_LEN] = '\0';
		if (nrefs > 0 &&
		    bsearch(&key, refs, nrefs, sizeof *refs, lbd_store_cmp_str) != NULL)
			continue;
		if (unlink(p) == 0) {
			lbd_store_uncount(s, (uint64_t)st.st_size);
			lbd_store_owners_drop(s, hex);
			removed++;
		}
	}
	closedir(d);
	lbd_store_refs_free(refs, nrefs);
	/* owners a crash left without their asset */
	(void)lbd_store_owners_sweep(s, min_age_s > STALE_TEMP_S ? min_age_s :
				     STALE_TEMP_S);
	return removed;
}
