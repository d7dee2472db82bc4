/* A job sent as multipart/form-data (POST /api/v1/jobs, and
 * POST /api/v1/preview's): its "job" part, and its "exemplar",
 * "exemplar_normals", "normal" and "position" files checked as uploads
 * are, the job document pointed at them, the files stored only once the
 * job is accepted (checked on the
 * verification pool, api_assets.c: the request is suspended meanwhile and
 * its handler called again; the exemplar's normal map, a part or a
 * stored asset the document names, decoded there by the job's
 * exemplar_guide for what it holds); the document is parsed by api_parse.c,
 * whose resolver of asset references knows those checked parts. */
#include <config.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io/job.h"
#include "server/api/api.h"
#include "server/api/auth.h"
#include "server/sched/sched_assets.h"

#define EXN_PREFIX "exemplar_normals: "

/* Replace a reference naming an uploaded file by that upload's asset id. */
static int
swap_ref(json_t *v, const lbd_upload *ups, size_t n)
{
	size_t i;

	if (!json_is_string(v))
		return 0;
	for (i = 0; i < n; i++)
		if (ups[i].filename != NULL &&
		    strcmp(json_string_value(v), ups[i].filename) == 0)
			return json_string_set(v, ups[i].id) == 0 ? 0 : -1;
	return 0;
}

/* Point parent[key] (normals, guide.position) at n uploads: absent, it
 * takes them in part order; a name of an uploaded file takes that upload's
 * id; anything else is left for the resolver to check as an asset id. */
static int
point_refs(json_t *parent, const char *key, const lbd_upload *ups, size_t n)
{
	json_t *v, *a;
	size_t i;

	if (n == 0)
		return 0;
	v = json_object_get(parent, key);
	if (v == NULL) {
		if (n == 1)
			return json_object_set_new(parent, key,
						   json_string(ups[0].id));
		a = json_array();
		if (a == NULL)
			return -1;
		for (i = 0; i < n; i++)
			if (json_array_append_new(a, json_string(ups[i].id)) != 0) {
				json_decref(a);
				return -1;
			}
		return json_object_set_new(parent, key, a);
	}
	if (json_is_array(v)) {
		for (i = 0; i < json_array_size(v); i++)
			if (swap_ref(json_array_get(v, i), ups, n) != 0)
				return -1;
		return 0;
	}
	return swap_ref(v, ups, n);
}

/* Point doc[key] (exemplar, exemplar_normals: one file) at upload u:
 * absent, it takes u's id; the name of an uploaded file (of ups, n) that
 * upload's id; anything else is left for the resolver. */
static int
point_one(json_t *doc, const char *key, const lbd_upload *u,
	  const lbd_upload *ups, size_t n)
{
	json_t *v;

	if (u == NULL)
		return 0;
	v = json_object_get(doc, key);
	if (v == NULL)
		return json_object_set_new(doc, key, json_string(u->id)) != 0 ?
		       -1 : 0;
	return swap_ref(v, ups, n);
}

/* Point the document's exemplar, exemplar_normals, normals and
 * guide.position at the uploaded assets of p (point_one, point_refs). */
static int
point_doc(json_t *doc, const lbd_parts *p)
{
	json_t *guide;

	/* a file name names the part of its own field */
	if (point_one(doc, "exemplar", p->ex, p->ex, p->nex) != 0 ||
	    point_one(doc, "exemplar_normals", p->exn, p->exn, p->nexn) != 0)
		return -1;
	if (point_refs(doc, "normals", p->nm, p->nn) != 0)
		return -1;
	if (p->np == 0)
		return 0;
	guide = json_object_get(doc, "guide");
	if (guide == NULL) {
		guide = json_object();
		if (json_object_set_new(doc, "guide", guide) != 0)
			return -1;
	}
	/* not an object: left alone, the parser says what is wrong */
	return json_is_object(guide) ? point_refs(guide, "position", p->pos,
						  p->np) : 0;
}

/* The job's guide.layer (`guide` = "guide"; "exemplar_guide": the
 * exemplar's normal map's), when it is a string that fits: the layer the
 * normal maps must hold ("" = the reader's choice; anything else is left
 * for the parser to refuse). */
static void
job_layer(const json_t *job, const char *guide, char *buf, size_t cap)
{
	const json_t *g = json_is_object(job) ? json_object_get(job, guide) : NULL;
	const json_t *l = json_is_object(g) ? json_object_get(g, "layer") : NULL;

	buf[0] = '\0';
	if (json_is_string(l) && strlen(json_string_value(l)) < cap)
		snprintf(buf, cap, "%s", json_string_value(l));
}

/* The exemplar's normal map's part c is checked for its content too
 * (api.h, lbd_check.exn) by the job's exemplar_guide: the document
 * parsed without its references resolved nor its inputs required, for
 * those settings only. A document that does not parse is left to the
 * parser, which answers it after the checks; its map's content is then
 * not checked here. */
static void
exn_settings(const json_t *job, lbd_check *c)
{
	lb_error e;

	lb_error_clear(&e);
	if (job != NULL &&
	    lb_job_from_json(job, &c->exn_spec, 0, NULL, NULL, &e) == 0)
		c->exn = 1;
}

/* A job without an exemplar_normals part whose document names a stored
 * asset as exemplar_normals (one r may read: another client's is left to
 * the parser, which answers it as unknown): that asset's content is
 * checked with the parts (c, the item after them: exn_stored). 1 when c
 * is that check, else 0 (c left empty). */
static int
exn_asset(lbd_request *r, const json_t *job, const lbd_parts *p,
	  lbd_check *c)
{
	const char *id;

	if (p->nexn > 0)
		return 0;
	exn_settings(job, c);
	id = c->exn ? c->exn_spec.exemplar_normals : NULL;
	if (id != NULL && strlen(id) < sizeof c->id &&
	    lbd_store_asset_exists(lbd_srv(r)->store, id) &&
	    lbd_auth_may_read_asset(r, id)) {
		snprintf(c->id, sizeof c->id, "%s", id);
		c->exn_stored = 1;
		return 1;
	}
	if (c->exn)
		lb_spec_free(&c->exn_spec);
	c->exn = 0;
	return 0;
}

int
lbd_api_parts_collect(lbd_request *r, lbd_parts *p, enum MHD_Result *ret)
{
	size_t i;

	memset(p, 0, sizeof *p);
	for (i = 0; i < r->nparts; i++) {
		const char *name = r->parts[i].name != NULL ? r->parts[i].name : "";

		if (strcmp(name, "job") == 0) {
			if (p->job != NULL) {
				*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST,
						       "bad_multipart", "job",
						       "more than one \"job\" part");
				return -1;
			}
			p->job = &r->parts[i];
		} else if (strcmp(name, "exemplar") == 0) {
			if (++p->nex > 1) {
				*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST,
						       "bad_multipart", "exemplar",
						       "more than one \"exemplar\" part: a job has one exemplar");
				return -1;
			}
		} else if (strcmp(name, "exemplar_normals") == 0) {
			if (++p->nexn > 1) {
				*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST,
						       "bad_multipart", "exemplar_normals",
						       "more than one \"exemplar_normals\" part: an exemplar has one normal map");
				return -1;
			}
		} else if (strcmp(name, "normal") == 0) {
			p->nn++;
		} else if (strcmp(name, "position") == 0) {
			p->np++;
		} else {
			*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST,
					       "bad_multipart", NULL,
					       "unknown part \"%.64s\": the parts are \"job\", \"exemplar\", \"exemplar_normals\", \"normal\" and \"position\"",
					       name);
			return -1;
		}
	}
	if (p->job == NULL) {
		*ret = lbd_reply_error(r, MHD_HTTP_BAD_REQUEST, "bad_multipart",
				       "job",
				       "no \"job\" part: a multipart request needs the job document as a part named \"job\"");
		return -1;
	}
	p->n = p->nex + p->nexn + p->nn + p->np;
	p->all = calloc(p->n + 1, sizeof(*p->all));
	if (p->all == NULL) {
		*ret = lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "out of memory for %zu normal parts",
				       p->nn + p->np);
		return -1;
	}
	p->ex = p->nex > 0 ? p->all : NULL;
	p->exn = p->nexn > 0 ? p->all + p->nex : NULL;
	p->nm = p->all + p->nex + p->nexn;
	p->pos = p->nm + p->nn;
	return 0;
}

int
lbd_api_parts_check(lbd_request *r, const json_t *job, lbd_parts *p,
		    enum MHD_Result *ret)
{
	size_t n = p->n, k = 0, kn = 0, kp = 0, nitems;
	lbd_check *items = calloc(n + 1, sizeof *items), *done = NULL;
	char layer[LB_EXR_LAYER_MAX], ex_layer[LB_EXR_LAYER_MAX];
	int rc;

	if (items == NULL) {
		*ret = lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "out of memory for %zu uploaded parts", n);
		return -1;
	}
	job_layer(job, "guide", layer, sizeof layer);
	job_layer(job, "exemplar_guide", ex_layer, sizeof ex_layer);
	/* the uploads in the order of p->all: the exemplar, its normal map,
	 * the normal maps, the position passes, each in part order */
	for (int pass = 0; pass < 4; pass++)
		for (size_t i = 0; i < r->nparts; i++) {
			const lbd_part *q = &r->parts[i];
			static const char *const names[] = {
				"exemplar", "exemplar_normals", "normal",
				"position"
			};
			lbd_upload *u;

			if (q->name == NULL || strcmp(q->name, names[pass]) != 0 ||
			    k >= n)
				continue;
			u = &p->all[k];
			u->part = q;
			u->filename = q->filename;
			if (pass == 0)
				snprintf(u->field, sizeof u->field, "exemplar");
			else if (pass == 1)
				snprintf(u->field, sizeof u->field,
					 "exemplar_normals");
			else if (pass == 2)
				snprintf(u->field, sizeof u->field, "normals[%zu]", kn++);
			else
				snprintf(u->field, sizeof u->field,
					 "guide.position[%zu]", kp++);
			items[k].data = q->data;
			items[k].len = q->len;
			if (pass == 1 || pass == 2) {
				items[k].normals = 1;
				memcpy(items[k].layer, pass == 1 ? ex_layer : layer,
				       sizeof layer);
			}
			if (pass == 1)
				exn_settings(job, &items[k]);
			k++;
		}
	nitems = n + exn_asset(r, job, p, &items[n]);
	rc = lbd_api_checks_run(r, items, nitems, &done, ret);
	if (rc != 0)
		return rc;	/* suspended (1), or refused */
	if (nitems > n && done[n].checked && done[n].rc != 0) {
		lb_error e = done[n].err;

		lbd_exn_name_asset(&e, done[n].id);
		*ret = lbd_reply_error(r, done[n].status, done[n].code,
				       "exemplar_normals", "%s", e.msg);
		return -1;
	}
	for (size_t i = 0; i < n; i++) {
		lbd_upload *u = &p->all[i];
		const lbd_check *c = &done[i];

		if (c->checked && c->rc != 0) {
			lb_error e = c->err;

			/* the exemplar's: exemplar_guide.layer, not guide's;
			 * its content's finding after the part's name, as
			 * the CLI's after the file's */
			if (u == p->exn) {
				lbd_exn_layer_error(&e);
				if (strncmp(e.msg, EXN_PREFIX,
					    strlen(EXN_PREFIX)) == 0)
					memmove(e.msg, e.msg + strlen(EXN_PREFIX),
						strlen(e.msg + strlen(EXN_PREFIX)) + 1);
			}
			*ret = lbd_reply_error(r, c->status, c->code, u->field,
					       "%s part (\"%.80s\"): %s",
					       u->part->name,
					       u->filename != NULL ? u->filename : "",
					       e.msg);
			return -1;
		}
		u->a = c->a;
		memcpy(u->id, c->a.id, sizeof u->id);
	}
	return 0;
}

int
lbd_api_parts_point(lbd_request *r, json_t *job, const lbd_parts *p,
		    enum MHD_Result *ret)
{
	/* not an object: left alone, the parser says what is wrong */
	if (json_is_object(job) &&
	    point_doc(job, p) != 0) {
		*ret = lbd_reply_error(r, MHD_HTTP_SERVICE_UNAVAILABLE,
				       "out_of_memory", NULL,
				       "out of memory editing the job document");
		return -1;
	}
	return 0;
}

int
lbd_api_parts_store(lbd_request *r, lbd_parts *p, enum MHD_Result *ret)
{
	size_t n = p->n;
	lb_error err;

	lb_error_clear(&err);
	for (size_t i = 0; i < n; i++) {
		lbd_upload *u = &p->all[i];
		unsigned st = 0;
		const char *code = NULL;
		int rc = lbd_api_put_image(lbd_srv(r), u->part->data,
					   u->part->len, &u->a, &st, &code,
					   &err);

		/* the uploader may read it back */
		if (rc == 0 && lbd_auth_claim_asset(r, u->a.id, &err) != 0) {
			rc = -1;
			st = err.code == LB_ENOSPACE ? 507 : 500;
			code = err.code == LB_ENOSPACE ? "insufficient_storage" :
			       "store_failed";
		}
		if (rc != 0) {
			*ret = lbd_reply_error(r, st, code, u->field,
					       "%s part (\"%.80s\"): %s",
					       u->part->name,
					       u->filename != NULL ? u->filename : "",
					       err.msg);
			return -1;
		}
	}
	return 0;
}

void
lbd_api_parts_free(lbd_parts *p)
{
	free(p->all);
	p->all = NULL;
}

json_t *
lbd_api_multipart_job(lbd_request *r, const char *key, lb_spec *spec,
		      enum MHD_Result *ret)
{
	json_t *doc = NULL, *job;
	lbd_parts p;

	if (lbd_api_parts_collect(r, &p, ret) != 0 ||
	    (doc = lbd_api_load_doc(r, p.job->data, p.job->len, "the job part",
				    ret)) == NULL)
		goto fail;
	job = json_is_object(doc) ? json_object_get(doc, key) : NULL;
	/* suspended while the files are checked (1): called again after */
	if (lbd_api_parts_check(r, job, &p, ret) != 0)
		goto fail;
	if (job == NULL) {
		*ret = lbd_api_reply_invalid_msg(r, key,
						 "%s: missing in the job part",
						 key);
		goto fail;
	}
	if (lbd_api_parts_point(r, job, &p, ret) != 0)
		goto fail;
	if (lbd_api_parse_job(r, job, &p, spec, ret) != 0)
		goto fail;
	/* valid: the files are kept as assets */
	if (lbd_api_parts_store(r, &p, ret) != 0) {
		lb_spec_free(spec);
		goto fail;
	}
	lbd_api_parts_free(&p);
	return doc;
fail:
	json_decref(doc);
	lbd_api_parts_free(&p);
	return NULL;
}

