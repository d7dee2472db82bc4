/* litblitd's previewer (preview.h): a thread pool (pool.h) of
 * max_previews threads and places whose tasks are previews, and the LRU
 * cache of prepared previews. */
#include "server/sched/preview.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "core/clock.h"
#include "io/job.h"
#include "io/png.h"
#include "server/sched/sched_assets.h"

#include "core/preview.h"
#include "io/field.h"

/* A prepared preview in the cache, shared by the renders using it. */
typedef struct entry {
	char key[LBD_ASSET_ID_LEN + 1];
	lb_preview *pv;
	size_t bytes;
	int refs;		/* the cache's (while listed) and each render's */
	int listed;
	struct entry *prev, *next;	/* head: used last */
} entry;

struct lbd_previewer {
	lbd_store *store;
	lbd_config cfg;
	lbd_pool *pool;
	pthread_mutex_t mu;		/* the cache, st */
	entry *head, *tail;
	size_t bytes, nentries;
	lbd_preview_stats st;
};

/* ---- the cache (pv->mu held) ---- */

static void
entry_unref(entry *e)
{
	if (--e->refs == 0) {
		lb_preview_free(e->pv);
		free(e);
	}
}

static void
unlist(lbd_previewer *pv, entry *e)
{
	if (e->prev)
		e->prev->next = e->next;
	else
		pv->head = e->next;
	if (e->next)
		e->next->prev = e->prev;
	else
		pv->tail = e->prev;
	e->prev = e->next = NULL;
	e->listed = 0;
	pv->bytes -= e->bytes;
	pv->nentries--;
}

static void
push_front(lbd_previewer *pv, entry *e)
{
	e->prev = NULL;
	e->next = pv->head;
	if (pv->head)
		pv->head->prev = e;
	pv->head = e;
	if (pv->tail == NULL)
		pv->tail = e;
	e->listed = 1;
	pv->bytes += e->bytes;
	pv->nentries++;
}

static entry *
find(lbd_previewer *pv, const char *key)
{
	for (entry *e = pv->head; e != NULL; e = e->next)
		if (strcmp(e->key, key) == 0)
			return e;
	return NULL;
}

/* Drop the least recently used entries until the cache is within its
 * budget; an entry a render still uses is freed when it is done. */
static void
trim(lbd_previewer *pv)
{
	while (pv->tail != NULL && pv->bytes > pv->cfg.preview_cache_bytes) {
		entry *e = pv->tail;

		unlist(pv, e);
		entry_unref(e);
	}
}

/* ---- one preview ---- */

/* The cache key: the SHA-256 of what the preparation reads, the job
 * document without what each frame reads (lighting, alpha, anchor_grid,
 * local edits, layers, output, frames), with the frame's map and position
 * pass in place of the lists, and the size (exemplar_normals and
 * exemplar_guide, when the job has them, stay). Anything not named here is
 * part of the key, so a field added to the job later cannot make two
 * different preparations share an entry. */
static int
cache_key(const lbd_preview_req *req, char key[LBD_ASSET_ID_LEN + 1],
	  lb_error *err)
{
	const lb_spec *s = &req->spec;
	int i = s->n_normals > 1 ? req->frame : 0;
	json_t *doc = lb_job_to_json(s), *o;
	char *text;

	if (doc == NULL)
		return lb_error_nomem(err, "preview key");
	json_object_del(doc, "name");
	json_object_del(doc, "frames");
	json_object_del(doc, "fps");
	json_object_del(doc, "lighting");
	json_object_del(doc, "layers");
	json_object_del(doc, "output");
	if ((o = json_object_get(doc, "params")) != NULL) {
		json_object_del(o, "alpha");
		json_object_del(o, "anchor_grid");
	}
	if ((o = json_object_get(doc, "edits")) != NULL)
		json_object_del(o, "local");
	json_object_set_new(doc, "normals", json_string(s->normals[i]));
	if ((o = json_object_get(doc, "guide")) != NULL)
		json_object_set_new(o, "position", i < s->n_position ?
				    json_string(s->position[i]) : json_null());
	json_object_set_new(doc, "map0", s->n_normals > 1 && s->n_position > 0 ?
			    json_string(s->normals[0]) : json_null());
	json_object_set_new(doc, "size", json_integer(req->size));
	text = json_dumps(doc, JSON_COMPACT | JSON_SORT_KEYS);
	json_decref(doc);
	if (text == NULL)
		return lb_error_nomem(err, "preview key");
	lbd_store_asset_id(text, strlen(text), key);
	free(text);
	return 0;
}

/* The exemplar's decode, and its normal map's when the job has one, on a
 * thread of its own beside the map's. */
typedef struct ex_read {
	lbd_previewer *pv;
	const lb_spec *spec;
	lb_image *ex;
	lb_guide *exn;
	lb_error err;
} ex_read;

static void *
read_exemplar(void *arg)
{
	ex_read *x = arg;

	lb_error_clear(&x->err);
	x->ex = lbd_asset_exemplar(x->pv->store, &x->pv->cfg, x->spec->exemplar,
				   &x->err);
	if (x->ex != NULL && x->spec->exemplar_normals != NULL &&
	    (x->exn = lbd_asset_exemplar_normals(x->pv->store, &x->pv->cfg,
						 x->spec, &x->err)) == NULL) {
		lb_image_free(x->ex);
		x->ex = NULL;
	}
	return NULL;
}

/* 0 when what a preview of ex and map at `size` (with exemplar normals
 * when exn) holds fits the cache;
 * else -1 with err: an entry larger than the whole budget would be
 * dropped as soon as it is made, so every repeat would prepare it again.
 * A budget of 0 keeps nothing, by choice: everything "fits". */
static int
fits(const lbd_previewer *pv, const lb_image *ex, const lb_guide *map,
     int size, int exn, lb_error *err)
{
	size_t need = lb_preview_bytes_for(ex->w, ex->h, map->w, map->h, size,
					   exn);
	size_t budget = pv->cfg.preview_cache_bytes;

	if (budget == 0 || need <= budget)
		return 0;
	return lb_error_set(err, LB_ELIMIT, "exemplar",
			    "exemplar: a %dx%d exemplar with a %dx%d map at size %d prepares %.1f MiB, more than the whole preview cache (preview_cache_bytes = %.1f MiB); use a smaller exemplar or size",
			    ex->w, ex->h, map->w, map->h, size,
			    (double)need / (1 << 20), (double)budget / (1 << 20));
}

/* A new preparation for req: its inputs read (the exemplar and the map at
 * once, on two threads) and made smaller; `stop` is the request's
 * deadline. */
static entry *
prepare(lbd_previewer *pv, const lbd_preview_req *req, const char *key,
	const lb_cancel *stop, lb_error *err)
{
	const lb_spec *s = &req->spec;
	int i = s->n_normals > 1 ? req->frame : 0;
	lb_image *ex = NULL;
	lb_guide *map = NULL, *map0 = NULL;
	entry *e = calloc(1, sizeof *e);
	ex_read x = { pv, s, NULL, NULL, { 0 } };
	pthread_t t;
	int threaded;

	if (e == NULL) {
		lb_error_nomem(err, "preview");
		return NULL;
	}
	memcpy(e->key, key, sizeof e->key);
	threaded = pthread_create(&t, NULL, read_exemplar, &x) == 0;
	map = lbd_asset_map(pv->store, &pv->cfg, s, i, err);
	if (threaded)
		pthread_join(t, NULL);
	else
		read_exemplar(&x);
	/* the exemplar's error first, as a job reports it */
	if ((ex = x.ex) == NULL)
		*err = x.err;
	if (ex != NULL && map != NULL && fits(pv, ex, map, req->size, x.exn != NULL, err) == 0 &&
	    (!(s->n_normals > 1 && s->n_position > 0) ||
	     (map0 = i == 0 ? map :
		     lbd_asset_map(pv->store, &pv->cfg, s, 0, err)) != NULL))
		e->pv = lb_preview_new_exn(s, ex, x.exn, map, map0, req->size,
					   stop, err);
	if (map0 != map)
		lb_guide_free(map0);
	lb_guide_free(map);
	lb_image_free(ex);
	lb_guide_free(x.exn);	/* the preview keeps its own, smaller */
	if (e->pv == NULL) {
		free(e);
		return NULL;
	}
	e->bytes = lb_preview_bytes(e->pv);
	return e;
}

/* A preview on a pool thread; its deadline (preview_timeout) starts
 * now. The drain's flag is not polled: a preview is short, and the
 * daemon waits for it. */
static void
run(void *owner, lbd_pool_task *t, const atomic_int *drained)
{
	lbd_previewer *pv = owner;
	lbd_preview_req *req = (lbd_preview_req *)((char *)t -
						   offsetof(lbd_preview_req, task));
	(void)drained;
	char key[LBD_ASSET_ID_LEN + 1];
	lb_raster *r = NULL;
	double t0 = lb_clock_mono(), t1;
	entry *e = NULL;
	lb_cancel stop = { NULL, 0.0 };

	if (pv->cfg.preview_timeout_s > 0)
		stop.deadline = t0 + pv->cfg.preview_timeout_s;
	lb_error_clear(&req->err);
	if (cache_key(req, key, &req->err) < 0)
		goto out;
	pthread_mutex_lock(&pv->mu);
	if ((e = find(pv, key)) != NULL) {
		e->refs++;
		unlist(pv, e);
		push_front(pv, e);
		pv->st.hits++;
		req->cached = 1;
	} else {
		pv->st.misses++;
	}
	pthread_mutex_unlock(&pv->mu);
	if (e == NULL) {
		entry *had;

		if ((e = prepare(pv, req, key, &stop, &req->err)) == NULL)
			goto out;
		req->prepare_s = lb_clock_mono() - t0;
		pthread_mutex_lock(&pv->mu);
		if ((had = find(pv, key)) != NULL) {
			/* another thread prepared the same meanwhile: its
			 * entry is used, this one goes */
			had->refs++;
		} else {
			e->refs = 2;	/* the cache's and this render's */
			push_front(pv, e);
			trim(pv);
		}
		pthread_mutex_unlock(&pv->mu);
		if (had != NULL) {
			lb_preview_free(e->pv);
			free(e);
			e = had;
		}
	}
	t1 = lb_clock_mono();
	if (lb_preview_render_until(e->pv, &req->spec, req->frame, &stop, &r,
				    &req->err) == 0 &&
	    lb_png_encode(r, 1, &req->png, &req->len, &req->err) == 0)
		req->ok = 1;
	req->render_s = lb_clock_mono() - t1;
	lb_raster_free(r);
out:
	if (!req->ok && req->err.code == LB_ECANCELED)
		lb_error_set(&req->err, LB_ECANCELED, NULL,
			     "the preview stopped after %.0f s: it took longer than preview_timeout (%d s)",
			     lb_clock_mono() - t0, pv->cfg.preview_timeout_s);
	lb_field_name(&req->err);	/* a core error names its field */
	pthread_mutex_lock(&pv->mu);
	if (e != NULL)
		entry_unref(e);
	if (req->ok) {
		pv->st.rendered++;
		pv->st.seconds += lb_clock_mono() - t0;
	} else {
		pv->st.failed++;
	}
	pthread_mutex_unlock(&pv->mu);
}

/* ---- life cycle ---- */

lbd_previewer *
lbd_previewer_new(lbd_store *store, const lbd_config *cfg, lb_error *err)
{
	lbd_previewer *pv = calloc(1, sizeof *pv);
	int n = cfg->max_previews;

	if (pv == NULL) {
		lb_error_nomem(err, "previewer");
		return NULL;
	}
	pv->store = store;
	pv->cfg = *cfg;
	pthread_mutex_init(&pv->mu, NULL);
	/* one client may have every place: the form keeps two previews in
	 * flight while the light is dragged, and preview_timeout bounds
	 * each */
	if ((pv->pool = lbd_pool_new("preview", n, n, n, run, pv, err)) ==
	    NULL) {
		pthread_mutex_destroy(&pv->mu);
		free(pv);
		return NULL;
	}
	return pv;
}

int
lbd_previewer_submit(lbd_previewer *pv, lbd_preview_req *req, lb_error *err)
{
	int why = lbd_pool_submit(pv->pool, &req->task), running, queued;

	if (why == LBD_POOL_TAKEN)
		return 0;
	if (why == LBD_POOL_STOPPING)
		return lb_error_set(err, LB_EIO, NULL,
				    "the server is shutting down");
	pthread_mutex_lock(&pv->mu);
	pv->st.refused++;
	pthread_mutex_unlock(&pv->mu);
	lbd_pool_counts(pv->pool, &running, &queued);
	return lb_error_set(err, LB_ELIMIT, NULL,
			    "%d previews are rendering (max_previews); retry in a moment",
			    running + queued);
}

void
lbd_previewer_drain(lbd_previewer *pv)
{
	if (pv != NULL)
		lbd_pool_drain(pv->pool);
}

void
lbd_previewer_free(lbd_previewer *pv)
{
	if (pv == NULL)
		return;
	lbd_pool_free(pv->pool);
	while (pv->head != NULL) {
		entry *e = pv->head;

		unlist(pv, e);
		entry_unref(e);
	}
	pthread_mutex_destroy(&pv->mu);
	free(pv);
}

void
lbd_previewer_stats(lbd_previewer *pv, lbd_preview_stats *out)
{
	int running, queued;

	lbd_pool_counts(pv->pool, &running, &queued);
	pthread_mutex_lock(&pv->mu);
	*out = pv->st;
	out->cache_bytes = pv->bytes;
	out->cache_entries = pv->nentries;
	out->busy = running + queued;
	pthread_mutex_unlock(&pv->mu);
}
