/* The state dir's garbage collection: temporary files a crash left in
 * job folders, and assets no job refers to any more. */
#include <config.h>

#include "server/store/store_int.h"

#include <dirent.h>
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <jansson.h>

typedef struct hexset {
	char **v;
	size_t n, cap;
} hexset;

static void
hexset_add(hexset *h, const json_t *ref, int *bad)
{
	const char *id = json_string_value(ref);

	if (id == NULL || !lbd_store_asset_id_ok(id))
		return;
	if (h->n == h->cap) {
		size_t nc = h->cap ? h->cap * 2 : 64;
		char **nv = nc < SIZE_MAX / sizeof *nv ?
			    realloc(h->v, nc * sizeof *nv) : NULL;

		if (nv == NULL) {
			*bad = 1;
			return;
		}
		h->v = nv;
		h->cap = nc;
	}
	h->v[h->n] = strdup(id + ASSET_PREFIX_LEN);
	if (h->v[h->n] == NULL) {
		*bad = 1;
		return;
	}
	h->n++;
}

static void
hexset_free(hexset *h)
{
	for (size_t i = 0; i < h->n; i++)
		free(h->v[i]);
	free(h->v);
}

/* Every asset any job's spec.json names. -1 when the set could not be
 * built completely (out of memory, jobs folder unreadable): then nothing
 * may be collected. A job whose spec cannot be read names nothing. */
static int
referenced_assets(const lbd_store *s, hexset *h)
{
	char **ids = NULL;
	int n = 0, bad = 0;

	if (lbd_store_list_jobs(s, &ids, &n, NULL) < 0)
		return -1;
	for (int i = 0; i < n && !bad; i++) {
		char *text = lbd_store_job_read(s, ids[i], "spec.json", NULL);
		json_t *doc = text ? json_loads(text, 0, NULL) : NULL;
		const json_t *refs[2] = {
			json_object_get(doc, "normals"),
			json_object_get(json_object_get(doc, "guide"), "position")
		};

		hexset_add(h, json_object_get(doc, "exemplar"), &bad);
		for (int r = 0; r < 2; r++) {
			size_t k;
			const json_t *v;

			if (!json_is_array(refs[r])) {
				hexset_add(h, refs[r], &bad);
				continue;
			}
			json_array_foreach(refs[r], k, v)
				hexset_add(h, v, &bad);
		}
		json_decref(doc);
		free(text);
	}
	for (int i = 0; i < n; i++)
		free(ids[i]);
	free(ids);
	if (bad)
		return -1;
	if (h->n > 1)
		qsort(h->v, h->n, sizeof *h->v, lbd_store_cmp_str);
	return 0;
}

int
lbd_store_refs(const lbd_store *s, char ***refs, size_t *n)
{
	hexset h = { NULL, 0, 0 };

	if (referenced_assets(s, &h) < 0) {
		hexset_free(&h);
		return -1;
	}
	*refs = h.v;
	*n = h.n;
	return 0;
}

void
lbd_store_refs_free(char **refs, size_t n)
{
	hexset h = { refs, n, n };

	hexset_free(&h);
}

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
	hexset refs = { NULL, 0, 0 };
	struct dirent *de;
	time_t now = time(NULL);
	int removed = 0;
	DIR *d;

	if (referenced_assets(s, &refs) < 0) {
		hexset_free(&refs);
		return 0;
	}
	d = opendir(s->assets);
	if (d == NULL) {
		hexset_free(&refs);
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
		if (temp) {
			if (now - st.st_mtime >= STALE_TEMP_S &&
			    now - st.st_mtime >= min_age_s && unlink(p) == 0)
				lbd_store_uncount(s, (uint64_t)st.st_size);
			continue;
		}
		if (now - st.st_mtime < min_age_s)
			continue;
		memcpy(hex, name, HEX_LEN);
		hex[HEX_LEN] = '\0';
		if (refs.n > 0 &&
		    bsearch(&key, refs.v, refs.n, sizeof *refs.v, lbd_store_cmp_str) != NULL)
			continue;
		if (unlink(p) == 0) {
			lbd_store_uncount(s, (uint64_t)st.st_size);
			lbd_store_owners_drop(s, hex);
			removed++;
		}
	}
	closedir(d);
	hexset_free(&refs);
	/* owners a crash left without their asset */
	(void)lbd_store_owners_sweep(s, min_age_s > STALE_TEMP_S ? min_age_s :
				     STALE_TEMP_S);
	return removed;
}
