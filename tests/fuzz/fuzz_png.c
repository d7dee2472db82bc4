/* fuzz_png: bytes as an uploaded exemplar or normal map. Every PNG entry
 * point (probe, decode, verify), then what a normal map becomes (the guide,
 * with and without the y flip), and for small images the trip back through
 * the encoder. Aborts when the entry points disagree, a decoded sample
 * leaves [0, 1], a guide breaks its contract (unit normals on the
 * foreground, zero elsewhere, fg sorted) or a re-encoded image does not
 * decode to the same samples. */
#include <config.h>

#include "fuzz.h"
#include "fuzz_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/guide.h"
#include "io/png.h"

/* Small enough that the largest image a tiny compressed file can describe
 * still decodes in milliseconds. */
#define MAX_PIXELS (1u << 20)
/* Round trip only images up to this size (an encode per input). */
#define ROUNDTRIP_PIXELS 65536u

static void
check_image(const lb_image *img, const lb_png_info *info)
{
	size_t n;

	if (img->w != info->w || img->h != info->h || img->c != info->channels ||
	    img->c < 1 || img->c > 4)
		fz_fail("decoded %dx%dx%d, header info %dx%dx%d", img->w, img->h,
			img->c, info->w, info->h, info->channels);
	n = (size_t)img->w * img->h * img->c;
	for (size_t i = 0; i < n; i++)
		if (!(img->px[i] >= 0.0f && img->px[i] <= 1.0f))
			fz_fail("sample %zu is %g, outside [0, 1]", i,
				(double)img->px[i]);
}

static void
check_guide(const lb_guide *g, const lb_image *img)
{
	if (g->w != img->w || g->h != img->h ||
	    g->has_alpha != (img->c == 4))
		fz_fail("guide %dx%d (%u fg, alpha %d) of a %dx%dx%d image",
			g->w, g->h, g->nfg, g->has_alpha, img->w, img->h, img->c);
	fz_check_guide(g);
}

/* The y flip negates exactly the y components and changes nothing else. */
static void
check_flip(const lb_guide *a, const lb_guide *b)
{
	size_t npx = (size_t)a->w * a->h;

	if (a->nfg != b->nfg)
		fz_fail("flip_y changed the foreground (%u vs %u)", a->nfg,
			b->nfg);
	for (size_t i = 0; i < npx; i++)
		if (a->alpha[i] != b->alpha[i] || a->n[3 * i] != b->n[3 * i] ||
		    a->n[3 * i + 1] != -b->n[3 * i + 1] ||
		    a->n[3 * i + 2] != b->n[3 * i + 2])
			fz_fail("flip_y: pixel %zu is not the mirror image", i);
}

static void
normal_map(const lb_image *img)
{
	lb_guide *g, *gf;
	lb_error err;

	lb_error_clear(&err);
	g = lb_guide_from_image(img, 0, &err);
	if (img->c != 3 && img->c != 4) {
		if (g != NULL)
			fz_fail("a %d-channel image became a normal map", img->c);
		fz_check_error("lb_guide_from_image", &err);
		return;
	}
	if (g == NULL)
		fz_fail("lb_guide_from_image of %dx%dx%d: %s", img->w, img->h,
			img->c, err.msg);
	gf = lb_guide_from_image(img, 1, &err);
	if (gf == NULL)
		fz_fail("lb_guide_from_image (flip_y) failed: %s", err.msg);
	check_guide(g, img);
	check_guide(gf, img);
	check_flip(g, gf);
	lb_guide_free(g);
	lb_guide_free(gf);
}

/* Encode at the stored depth (low depths as 8) and decode again: the same
 * samples, bit for bit. */
static void
round_trip(const lb_image *img, const lb_png_info *info, int level)
{
	int depth = info->bit_depth == 16 ? 16 : 8;
	lb_raster *r;
	unsigned char *png = NULL;
	size_t len = 0;
	lb_png_info info2;
	lb_image *back;
	lb_error err;

	lb_error_clear(&err);
	r = lb_raster_from_image(img, depth, &err);
	if (r == NULL)
		fz_fail("lb_raster_from_image: %s", err.msg);
	if (lb_png_encode(r, level, &png, &len, &err) != 0)
		fz_fail("lb_png_encode of %dx%dx%d at %d bits: %s", img->w,
			img->h, img->c, depth, err.msg);
	lb_raster_free(r);
	back = lb_png_decode(png, len, MAX_PIXELS, &info2, &err);
	if (back == NULL)
		fz_fail("our own PNG does not decode: %s", err.msg);
	if (back->w != img->w || back->h != img->h || back->c != img->c ||
	    info2.bit_depth != depth ||
	    memcmp(back->px, img->px,
		   (size_t)img->w * img->h * img->c * sizeof(float)) != 0)
		fz_fail("round trip of %dx%dx%d at %d bits changed the samples",
			img->w, img->h, img->c, depth);
	lb_image_free(back);
	free(png);
}

/* LB_FUZZ_VERBOSE set: one line per input saying what it decoded to. */
static int
verbose(void)
{
	static int v = -1;

	if (v < 0)
		v = getenv("LB_FUZZ_VERBOSE") != NULL;
	return v;
}

int
LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	lb_png_info probe, dec, ver;
	lb_error err, verr;
	lb_image *img;
	int probed, verified;

	lb_error_clear(&err);
	probed = lb_png_probe(data, size, MAX_PIXELS, &probe, &err) == 0;
	if (!probed)
		fz_check_error("lb_png_probe", &err);

	lb_error_clear(&err);
	img = lb_png_decode(data, size, MAX_PIXELS, &dec, &err);
	lb_error_clear(&verr);
	verified = lb_png_verify(data, size, MAX_PIXELS, &ver, &verr) == 0;
	if (img == NULL)
		fz_check_error("lb_png_decode", &err);
	if (!verified)
		fz_check_error("lb_png_verify", &verr);
	if ((img != NULL) != verified)
		fz_fail("lb_png_decode %s but lb_png_verify %s (%s%s)",
			img != NULL ? "succeeded" : "failed",
			verified ? "succeeded" : "failed", err.msg, verr.msg);
	if (verbose()) {
		if (img == NULL)
			fprintf(stderr, "fuzz_png: refused: %s\n", err.msg);
		else
			fprintf(stderr, "fuzz_png: %dx%d, %d channels, %d bits, colour type %d%s\n",
				dec.w, dec.h, dec.channels, dec.bit_depth,
				dec.color_type, dec.interlaced ? ", interlaced" : "");
	}
	if (img == NULL)
		return 0;
	if (!probed)
		fz_fail("decoded a PNG whose header lb_png_probe refused");
	if (dec.w != probe.w || dec.h != probe.h ||
	    dec.bit_depth != probe.bit_depth ||
	    dec.color_type != probe.color_type ||
	    dec.interlaced != probe.interlaced || dec.channels != ver.channels ||
	    dec.channels < probe.channels)
		fz_fail("probe, decode and verify disagree on the header");
	check_image(img, &dec);
	normal_map(img);
	if ((uint64_t)img->w * (uint64_t)img->h <= ROUNDTRIP_PIXELS)
		round_trip(img, &dec, size > 0 ? data[size - 1] % 10 : 1);
	lb_image_free(img);
	return 0;
}
