/* The state dir's size budget (max_store_bytes): the bytes its files
 * take, counted once at start and then at every write and removal (and
 * the frames the Slurm nodes write, once the scheduler sees them), and
 * the room made for a write by evicting assets no job refers to, oldest
 * first. Without a budget nothing is counted. */
#include <config.h>

#include "server/store/store.h"
#include "server/store/store_int.h"
#include "server/store/store_owner.h"
#include "server/store/store_refs.h"

#include <dirent.h>
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* The bytes of the regular files under dir, `depth` levels down at most
 * (the state dir has two: assets/, jobs/<id>/). -1 when a folder cannot
 * be read. */
static int
dir_bytes(const char *dir, int depth, uint64_t *sum)
{
	DIR *d = opendir(dir);
	struct dirent *de;
	int rc = 0;

	if (d == NULL)
		return -1;
	while (rc == 0 && (de = readdir(d)) != NULL) {
		char p[PATH_MAX];
		struct stat st;

		if (strcmp(de->d_name, ".") == 0 || strcmp(de->d_name, "..") == 0 ||
		    lbd_store_fmt_path(p, sizeof p, "%s/%s", dir, de->d_name) < 0 ||
		    lstat(p, &st) < 0)
			continue;
		if (S_ISREG(st.st_mode) && !lbd_store_uncounted(de->d_name))
			*sum += (uint64_t)st.st_size;
		else if (S_ISDIR(st.st_mode) && depth > 0)
			rc = dir_bytes(p, depth - 1, sum);
	}
	closedir(d);
	return rc;
}

int
lbd_store_set_budget(lbd_store *s, uint64_t bytes, lb_error *err)
{
	uint64_t sum = 0;

	s->budget = bytes;
	if (bytes == 0)
		return 0;
	if (dir_bytes(s->dir, 2, &sum) < 0)
		return lb_error_set(err, LB_EIO, NULL,
				    "cannot measure the state dir %s: %s", s->dir,
				    LB_STRERROR(errno));
	atomic_store(&s->used, sum);
	return 0;
}

uint64_t
lbd_store_frame_adopt(lbd_store *s, const char *id, unsigned layers, int f)
{
	uint64_t sum = 0;

	if (s->budget == 0)
		return 0;
	for (int l = 0; l < LB_NLAYERS; l++) {
		char path[PATH_MAX];
		struct stat st;

		if ((layers & LB_LAYER_BIT(l)) &&
		    lbd_store_frame_path(s, id, (lb_layer)l, f, path,
					 sizeof path) == 0 &&
		    stat(path, &st) == 0 && S_ISREG(st.st_mode))
			sum += (uint64_t)st.st_size;
	}
	lbd_store_count(s, sum);
	return sum;
}

uint64_t
lbd_store_job_file_adopt(lbd_store *s, const char *id, const char *file)
{
	char path[PATH_MAX];
	struct stat st;
	lb_error err;

	if (s->budget == 0 ||
	    lbd_store_job_file_path(s, id, file, path, sizeof path, &err) < 0 ||
	    stat(path, &st) != 0 || !S_ISREG(st.st_mode))
		return 0;
	lbd_store_count(s, (uint64_t)st.st_size);
	return (uint64_t)st.st_size;
}

uint64_t
lbd_store_used(const lbd_store *s)
{
	return s->budget > 0 ? atomic_load(&s->used) : 0;
}

uint64_t
lbd_store_budget(const lbd_store *s)
{
	return s->budget;
}

typedef struct victim {
	char name[HEX_LEN + 5];
	time_t mtime;
	uint64_t size;
} victim;

static int
older_first(const void *a, const void *b)
{
	const victim *x = a, *y = b;

	if (x->mtime != y->mtime)
		return x->mtime < y->mtime ? -1 : 1;
	return strcmp(x->name, y->name);
}

/* The assets no job names and older than EVICT_MIN_AGE_S, oldest first:
 * a malloc'd array of *n, or NULL (none, or not known for sure). */
static victim *
candidates(lbd_store *s, size_t *n)
{
	char **refs = NULL;
	size_t nrefs = 0, cap = 0;
	victim *v = NULL;
	struct dirent *de;
	time_t now = time(NULL);
	DIR *d;

	*n = 0;
	if (lbd_store_refs(s, &refs, &nrefs) < 0)
		return NULL;
	if ((d = opendir(s->assets)) == NULL) {
		lbd_store_refs_free(refs, nrefs);
		return NULL;
	}
	while ((de = readdir(d)) != NULL) {
		char hex[HEX_LEN + 1], p[PATH_MAX];
		const char *key = hex;
		struct stat st;

		if (!(strlen(de->d_name) == HEX_LEN + 4 &&
		      lbd_store_hex_ok(de->d_name, HEX_LEN) &&
		      strcmp(de->d_name + HEX_LEN, ".png") == 0))
			continue;
		memcpy(hex, de->d_name, HEX_LEN);
		hex[HEX_LEN] = '\0';
		if (nrefs > 0 && bsearch(&key, refs, nrefs, sizeof *refs,
					 lbd_store_cmp_str) != NULL)
			continue;
		if (lbd_store_fmt_path(p, sizeof p, "%s/%s", s->assets,
				       de->d_name) < 0 ||
		    lstat(p, &st) < 0 || !S_ISREG(st.st_mode) ||
		    now - st.st_mtime < EVICT_MIN_AGE_S)
			continue;
		if (*n == cap) {
			size_t nc = cap ? cap * 2 : 64;
			victim *nv = nc < SIZE_MAX / sizeof *nv ?
				     realloc(v, nc * sizeof *nv) : NULL;

			if (nv == NULL)
				break;
			v = nv;
			cap = nc;
		}
		memcpy(v[*n].name, de->d_name, HEX_LEN + 5);	/* checked above */
		v[*n].mtime = st.st_mtime;
		v[*n].size = (uint64_t)st.st_size;
		(*n)++;
	}
	closedir(d);
	lbd_store_refs_free(refs, nrefs);
	if (*n > 1)
		qsort(v, *n, sizeof *v, older_first);
	return v;
}

int
lbd_store_make_room(lbd_store *s, uint64_t bytes, int *evicted,
		    lb_error *err)
{
	victim *v;
	size_t n = 0;

	*evicted = 0;
	if (s->budget == 0 || atomic_load(&s->used) + bytes <= s->budget)
		return 0;
	v = candidates(s, &n);
	for (size_t i = 0; i < n &&
	     atomic_load(&s->used) + bytes > s->budget; i++) {
		char p[PATH_MAX];

		if (lbd_store_fmt_path(p, sizeof p, "%s/%s", s->assets,
				       v[i].name) == 0 && unlink(p) == 0) {
			char hex[HEX_LEN + 1];

			memcpy(hex, v[i].name, HEX_LEN);
			hex[HEX_LEN] = '\0';
			lbd_store_uncount(s, v[i].size);
			lbd_store_owners_drop(s, hex);
			(*evicted)++;
		}
	}
	free(v);
	if (atomic_load(&s->used) + bytes <= s->budget)
		return 0;
	return lb_error_set(err, LB_ENOSPACE, NULL,
			    "the state dir is at its budget (max_store_bytes %" PRIu64
			    ", %" PRIu64 " in use, %" PRIu64 " more needed, no asset left to evict); delete finished jobs or retry later",
			    s->budget, (uint64_t)atomic_load(&s->used), bytes);
}
