/* Allocation of float images and integer rasters, with sizes checked first. */
#include "image.h"

#include <stdlib.h>

static int
check_dims(int w, int h, int c, lb_error *err)
{
	if (w <= 0 || h <= 0 || w > LB_IMAGE_MAX_SIDE || h > LB_IMAGE_MAX_SIDE)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "image size %dx%d is outside 1..%d per side",
				    w, h, LB_IMAGE_MAX_SIDE);
	if (c < 1 || c > 4)
		return lb_error_set(err, LB_EINVAL, NULL,
				    "image has %d channels, expected 1..4", c);
	return 0;
}

lb_image *
lb_image_new(int w, int h, int c, lb_error *err)
{
	lb_image *img;
	size_t bytes;

	if (check_dims(w, h, c, err) < 0 ||
	    lb_size_mul((size_t)w * (size_t)h, (size_t)c, sizeof(float),
			LB_IMAGE_MAX_BYTES, &bytes, err) < 0)
		return NULL;
	img = malloc(sizeof *img);
	if (img == NULL)
		goto nomem;
	img->px = calloc(1, bytes);
	if (img->px == NULL)
		goto nomem;
	img->w = w;
	img->h = h;
	img->c = c;
	return img;
nomem:
	free(img);
	lb_error_nomem(err, "image");
	return NULL;
}

lb_image *
lb_image_dup(const lb_image *src, lb_error *err)
{
	lb_image *img = lb_image_new(src->w, src->h, src->c, err);
	size_t n = (size_t)src->w * src->h * src->c;

	if (img == NULL)
		return NULL;
	for (size_t i = 0; i < n; i++)
		img->px[i] = src->px[i];
	return img;
}

void
lb_image_free(lb_image *img)
{
	if (img == NULL)
		return;
	free(img->px);
	free(img);
}

lb_raster *
lb_raster_new(int w, int h, int channels, int depth, lb_error *err)
{
	lb_raster *r;
	size_t bytes;

	if (check_dims(w, h, channels, err) < 0)
		return NULL;
	if (depth != 8 && depth != 16) {
		lb_error_set(err, LB_EINVAL, NULL,
			     "raster depth %d, expected 8 or 16", depth);
		return NULL;
	}
	if (lb_size_mul((size_t)w * (size_t)h, (size_t)channels,
			(size_t)depth / 8, LB_IMAGE_MAX_BYTES, &bytes, err) < 0)
		return NULL;
	r = malloc(sizeof *r);
	if (r == NULL)
		goto nomem;
	r->data = calloc(1, bytes);
	if (r->data == NULL)
		goto nomem;
	r->w = w;
	r->h = h;
	r->channels = channels;
	r->depth = depth;
	r->stride = (size_t)w * channels * (depth / 8);
	return r;
nomem:
	free(r);
	lb_error_nomem(err, "raster");
	return NULL;
}

void
lb_raster_free(lb_raster *r)
{
	if (r == NULL)
		return;
	free(r->data);
	free(r);
}

lb_raster *
lb_raster_from_image(const lb_image *img, int depth, lb_error *err)
{
	lb_raster *r = lb_raster_new(img->w, img->h, img->c, depth, err);
	size_t n = (size_t)img->w * img->h * img->c;

	if (r == NULL)
		return NULL;
	if (depth == 16) {
		uint16_t *d = (uint16_t *)(void *)r->data;

		for (size_t i = 0; i < n; i++)
			d[i] = lb_q16(img->px[i]);
	} else {
		for (size_t i = 0; i < n; i++)
			r->data[i] = lb_q8(img->px[i]);
	}
	return r;
}
