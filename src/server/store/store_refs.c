/* The assets the jobs name: every asset id any job's spec.json holds
 * (exemplar, exemplar_normals, normals, guide.position), as the set of their digests that
 * the garbage collection and the budget's eviction must keep. */
#include <config.h>

#include "server/store/store.h"
#include "server/store/store_int.h"
#include "server/store/store_refs.h"

#include <stdlib.h>
#include <string.h>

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
		hexset_add(h, json_object_get(doc, "exemplar_normals"), &bad);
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
