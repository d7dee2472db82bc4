/* fuzz_exr: bytes as an uploaded OpenEXR normal map or position pass.
 * The upload check (lb_exr_verify), the header probe with the auto layer
 * and a named one, the decode into a guide with the conventions a job
 * could give (signed or packed, y/z flipped, world space, perspective),
 * and the position pass decode. Aborts when the entry points disagree
 * (a file the probe refuses decodes, or a verified file's probe of its
 * first part reports another size), a guide breaks its contract (unit normals on the
 * foreground, zero elsewhere, alpha in (0, 1], fg sorted and complete),
 * or a refusal has no message or is an internal error. */
#include <config.h>

#include "fuzz.h"
#include "fuzz_util.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "core/guide.h"
#include "io/exr.h"

/* The largest image a tiny file may describe still decodes quickly. */
#define MAX_PIXELS (1u << 20)

static void
check_guide(const lb_guide *g, const lb_exr_info *info)
{
	if (g->w != info->w || g->h != info->h)
		fz_fail("guide %dx%d of a %dx%d header", g->w, g->h, info->w,
			info->h);
	fz_check_guide(g);
}

int
LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static const char *const layers[] = { NULL, "Normal", "N", "" };
	lb_exr_info info, vinfo;
	lb_error err;
	lb_guide_conv cv;
	unsigned char last = size > 0 ? data[size - 1] : 0;
	int probed, verified;
	const char *layer = layers[last & 3];

	lb_error_clear(&err);
	verified = lb_exr_verify(data, size, MAX_PIXELS, &vinfo, &err) == 0;
	if (!verified)
		fz_check_error("lb_exr_verify", &err);
	lb_error_clear(&err);
	probed = lb_exr_probe(data, size, MAX_PIXELS, layer, &info, &err) == 0;
	if (!probed) {
		fz_check_error("lb_exr_probe", &err);
	} else if (verified && info.part == 0 &&
		   (info.w != vinfo.w || info.h != vinfo.h)) {
		/* verify reports the first part's window, a probe its layer's */
		fz_fail("probe %dx%d, verify %dx%d", info.w, info.h, vinfo.w,
			vinfo.h);
	}

	/* conventions from the input's last byte */
	memset(&cv, 0, sizeof cv);
	cv.signed_values = !(last & 4);
	cv.fg_by_length = 1;
	cv.flip_y = (last >> 3) & 1;
	cv.flip_z = (last >> 4) & 1;
	if (last & 32) {
		/* a camera turned about y by 40 degrees */
		double c = cos(0.7), s = sin(0.7);
		double m[9] = { c, 0, -s, 0, 1, 0, s, 0, c };

		cv.rotate = 1;
		memcpy(cv.m, m, sizeof m);
	}
	if (last & 64) {
		cv.perspective = 1;
		cv.tan_half_fov = tan(0.6);
	}
	lb_error_clear(&err);
	{
		lb_exr_info dinfo;
		lb_guide *g = lb_exr_decode_guide(data, size, MAX_PIXELS, layer, &cv,
						  &dinfo, &err);

		if (g == NULL) {
			fz_check_error("lb_exr_decode_guide", &err);
		} else {
			if (!probed)
				fz_fail("the probe refused what decodes: %s", err.msg);
			check_guide(g, &dinfo);
			lb_guide_free(g);
		}
	}
	lb_error_clear(&err);
	{
		lb_image *img = lb_exr_decode(data, size, MAX_PIXELS, layer, NULL,
					      &err);

		if (img == NULL) {
			fz_check_error("lb_exr_decode", &err);
		} else {
			if (!probed || img->w != info.w || img->h != info.h ||
			    (img->c != 3 && img->c != 4))
				fz_fail("decoded %dx%dx%d, probe %dx%d (%s)", img->w,
					img->h, img->c, info.w, info.h,
					probed ? "ok" : "refused");
			lb_image_free(img);
		}
	}
	return 0;
}
