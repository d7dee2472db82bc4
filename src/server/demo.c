/* The built-in sample job for `litblitd --demo`. */
#include <config.h>

#include "server/demo.h"

#include <stdlib.h>
#include <string.h>

#include "core/sample.h"
#include "io/png.h"

/* Encode img (8 or 16 bit) and store it; id receives the asset id. */
static int
put_image(lbd_store *store, const lb_image *img, int depth,
	  char id[LBD_ASSET_ID_LEN + 1], lb_error *err)
{
	lb_raster *r = lb_raster_from_image(img, depth, err);
	unsigned char *png = NULL;
	size_t len;
	int created, rc = -1;

	if (r != NULL && lb_png_encode(r, LB_PNG_DEFAULT_LEVEL, &png, &len, err) == 0)
		rc = lbd_store_put_asset(store, png, len, id, &created, err);
	free(png);
	lb_raster_free(r);
	return rc;
}

int
lbd_demo_submit(lbd_store *store, lbd_sched *sched,
		char id[LBD_JOB_ID_LEN + 1], lb_error *err)
{
	char ex_id[LBD_ASSET_ID_LEN + 1], nm_id[LBD_ASSET_ID_LEN + 1];
	lb_image *ex = lb_sample_exemplar(LB_SAMPLE_SIZE, LB_SAMPLE_SEED, err);
	lb_image *nm = ex ? lb_sample_normals(LB_SAMPLE_SIZE, LB_SAMPLE_SIZE, 0.0, err) : NULL;
	lb_spec spec;
	int rc = -1;

	lb_spec_init(&spec);
	if (nm == NULL || put_image(store, ex, 8, ex_id, err) < 0 ||
	    put_image(store, nm, 16, nm_id, err) < 0)
		goto out;
	snprintf(spec.name, sizeof spec.name, "litblit sample");
	spec.exemplar = strdup(ex_id);
	spec.normals = calloc(1, sizeof(char *));
	if (spec.exemplar == NULL || spec.normals == NULL ||
	    (spec.normals[0] = strdup(nm_id)) == NULL) {
		lb_error_nomem(err, "demo job");
		goto out;
	}
	spec.n_normals = 1;
	spec.frames = LB_SAMPLE_FRAMES;
	spec.layers = LB_SAMPLE_LAYERS;
	if (lb_spec_check(&spec, err) < 0)
		goto out;
	rc = lbd_sched_submit(sched, "demo", &spec, id, err);
out:
	lb_spec_free(&spec);
	lb_image_free(ex);
	lb_image_free(nm);
	return rc;
}
