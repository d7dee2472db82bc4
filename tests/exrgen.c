/* exrgen: an OpenEXR normal pass made from a PNG normal map, for the shell
 * and integration tests (written by OpenEXRCore, laid out as Blender lays
 * out a multilayer render unless told otherwise).
 *
 *   exrgen IN.png OUT.exr [--layer P] [--alpha NAME|none] [--half]
 *          [--compression none|rle|zips|zip|piz|pxr24|b44|b44a] [--tiled]
 *          [--camera CAM.json] [--flip-y] [--packed] [--position]
 *          [--data-window X0,Y0,X1,Y1] [--split]
 *   exrgen --bomb tile-side|tile|lines|ratio|samples|channels OUT.exr
 *
 * The normals n = 2v - 1 of IN (view space) go to P.X/Y/Z (default
 * ViewLayer.Normal; "" for R, G, B) as signed values, or as v with
 * --packed; with --camera (a camera-to-world 4x4, nested rows) they are
 * written in world space, R n; --flip-y negates y (DirectX style). The
 * PNG's alpha goes to NAME (default ViewLayer.Combined.A). Blender's
 * other layers come along (Combined.RGB, Depth.Z), and with --position a
 * ViewLayer.Position pass (x, y, depth of each pixel). --data-window
 * keeps only that window of pixels (the rest of the display window is
 * background); --split writes the normals and alpha in a second part
 * named "normals", the other layers in the first. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "exr_write.h"
#include "io/png.h"

/* exrgen --bomb KIND OUT.exr: a small file over one of lb_exr's limits
 * (src/io/exr.h), its chunks junk (the header refuses it first) unless
 * said: tile-side (tiles of 8192^2 over 16x16), tile (one 1024^2 tile of
 * 17 float channels: 68 MiB), lines (PIZ blocks of 32 lines 8192 wide, 65
 * float channels: 65 MiB), ratio (ZIP, 32x32 RGB float: a chunk stored
 * as it is, then one of 4 bytes that decodes to 6144), samples (2 parts
 * of 1024^2 with 40 half channels: 80 a pixel), channels (1025). */
static int
bomb(const char *kind, const char *out)
{
	static char names[1100][16];	/* "c%04d" of any int fits */
	static tx_chan ch[1100];
	static unsigned char junk[72 << 10];
	static const struct {
		const char *kind;
		int w, h, nch, half, tiled, tw, th;
		exr_compression_t comp;
		size_t packed;
		int parts;
	} k[] = {
		{ "tile-side", 16, 16, 3, 1, 1, 8192, 8192, EXR_COMPRESSION_NONE,
		  16 * 16 * 6, 1 },
		{ "tile", 1024, 1024, 17, 0, 1, 1024, 1024, EXR_COMPRESSION_ZIP,
		  sizeof junk, 1 },
		{ "lines", 8192, 32, 65, 0, 0, 0, 0, EXR_COMPRESSION_PIZ,
		  sizeof junk, 1 },
		{ "ratio", 32, 32, 3, 0, 0, 0, 0, EXR_COMPRESSION_ZIP, 0, 1 },
		{ "samples", 1024, 1024, 40, 1, 0, 0, 0, EXR_COMPRESSION_ZIP, 4, 2 },
		{ "channels", 4, 4, 1025, 1, 0, 0, 0, EXR_COMPRESSION_NONE,
		  4 * 1025 * 2, 1 },
	};

	for (size_t i = 0; i < sizeof k / sizeof k[0]; i++) {
		tx_part p[2];
		tx_packed pk[2] = { { junk, k[i].packed }, { junk, k[i].packed } };
		int rc;

		if (strcmp(kind, k[i].kind) != 0)
			continue;
		for (int c = 0; c < k[i].nch; c++) {
			if (c < 3)
				snprintf(names[c], sizeof names[c], "%c", "BGR"[c]);
			else
				snprintf(names[c], sizeof names[c], "c%04d", c);
			ch[c] = (tx_chan){ names[c], k[i].half, NULL };
		}
		for (int j = 0; j < 2; j++)
			p[j] = (tx_part){ j ? "b" : "a", ch, k[i].nch, { 0, 0, 0, 0 },
					  k[i].comp, k[i].tiled, k[i].tw, k[i].th, 0 };
		if (k[i].parts == 1)
			p[0].name = NULL;
		if (strcmp(kind, "ratio") == 0) {
			/* 16 lines a chunk, 12 bytes a pixel */
			pk[0].size = 32 * 16 * 12;
			pk[1] = (tx_packed){ "\x78\x9c\x03\x00", 4 };
		}
		rc = tx_write_packed(out, k[i].w, k[i].h, p, k[i].parts, pk, 2);
		if (rc != 0)
			fprintf(stderr, "exrgen: %s: %s\n", out,
				exr_get_default_error_message(rc));
		return rc != 0;
	}
	fprintf(stderr, "exrgen: no bomb \"%s\"\n", kind);
	return 2;
}

static int
usage(void)
{
	fprintf(stderr, "usage: exrgen IN.png OUT.exr [--layer P] [--alpha NAME|none] "
		"[--half] [--compression NAME] [--tiled] [--camera CAM.json] "
		"[--flip-y] [--packed] [--position]\n"
		"       exrgen --bomb tile-side|tile|lines|ratio|samples|channels OUT.exr\n");
	return 2;
}

static int
compression(const char *s, exr_compression_t *c)
{
	static const char *const names[] = {
		"none", "rle", "zips", "zip", "piz", "pxr24", "b44", "b44a"
	};

	for (int i = 0; i < (int)(sizeof names / sizeof names[0]); i++)
		if (strcmp(s, names[i]) == 0) {
			*c = (exr_compression_t)i;
			return 0;
		}
	return -1;
}

static int
read_camera(const char *path, double r[9])
{
	json_error_t je;
	json_t *m = json_load_file(path, 0, &je);

	if (m == NULL || json_array_size(m) != 4) {
		fprintf(stderr, "exrgen: %s: not a 4x4 matrix\n", path);
		return -1;
	}
	for (int i = 0; i < 3; i++) {
		double len = 0;

		for (int k = 0; k < 3; k++) {
			json_t *row = json_array_get(m, (size_t)k);

			r[k * 3 + i] = json_number_value(json_array_get(row, (size_t)i));
			len += r[k * 3 + i] * r[k * 3 + i];
		}
		len = sqrt(len);
		for (int k = 0; k < 3; k++)
			r[k * 3 + i] /= len;	/* rotation only */
	}
	json_decref(m);
	return 0;
}

int
main(int argc, char **argv)
{
	const char *in, *out, *layer = "ViewLayer.Normal";
	const char *alpha = "ViewLayer.Combined.A";
	exr_compression_t comp = EXR_COMPRESSION_ZIP;
	int half = 0, tiled = 0, flip_y = 0, packed = 0, position = 0, world = 0;
	int dw[4] = { 0, 0, 0, 0 }, split = 0, nsplit = 0;
	double r[9] = { 1, 0, 0, 0, 1, 0, 0, 0, 1 };
	char names[8][160];
	lb_image *img;
	lb_error err;
	float *pl[12];
	tx_chan ch[12];
	int nch = 0, w, h, rc;

	if (argc == 4 && strcmp(argv[1], "--bomb") == 0)
		return bomb(argv[2], argv[3]);
	if (argc < 3)
		return usage();
	in = argv[1];
	out = argv[2];
	for (int i = 3; i < argc; i++) {
		if (strcmp(argv[i], "--layer") == 0 && i + 1 < argc)
			layer = argv[++i];
		else if (strcmp(argv[i], "--alpha") == 0 && i + 1 < argc)
			alpha = argv[++i];
		else if (strcmp(argv[i], "--half") == 0)
			half = 1;
		else if (strcmp(argv[i], "--tiled") == 0)
			tiled = 1;
		else if (strcmp(argv[i], "--flip-y") == 0)
			flip_y = 1;
		else if (strcmp(argv[i], "--packed") == 0)
			packed = 1;
		else if (strcmp(argv[i], "--position") == 0)
			position = 1;
		else if (strcmp(argv[i], "--split") == 0)
			split = 1;
		else if (strcmp(argv[i], "--data-window") == 0 && i + 1 < argc) {
			if (sscanf(argv[++i], "%d,%d,%d,%d", &dw[0], &dw[1], &dw[2],
				   &dw[3]) != 4)
				return usage();
		}
		else if (strcmp(argv[i], "--compression") == 0 && i + 1 < argc) {
			if (compression(argv[++i], &comp) < 0)
				return usage();
		} else if (strcmp(argv[i], "--camera") == 0 && i + 1 < argc) {
			if (read_camera(argv[++i], r) < 0)
				return 1;
			world = 1;
		} else {
			return usage();
		}
	}
	img = lb_png_read_file(in, 0, NULL, &err);
	if (img == NULL) {
		fprintf(stderr, "exrgen: %s\n", err.msg);
		return 1;
	}
	w = img->w;
	h = img->h;
	for (int k = 0; k < 12; k++) {
		pl[k] = calloc((size_t)w * h, sizeof(float));
		if (pl[k] == NULL)
			return 1;
	}
	/* planes: 0..2 normal, 3 alpha, 4 depth, 5..7 position, 8..10 rgb */
	for (int i = 0; i < w * h; i++) {
		const float *v = img->px + (size_t)i * img->c;
		double n[3] = { 2.0 * v[0] - 1, 2.0 * v[1] - 1, 2.0 * v[2] - 1 };
		float a = img->c == 4 ? v[3] : 1.0f;

		if (img->c == 3 && v[0] == 0 && v[1] == 0 && v[2] == 0)
			a = 0;
		if (a > 0 && world) {
			double m[3];

			for (int k = 0; k < 3; k++)
				m[k] = r[k * 3] * n[0] + r[k * 3 + 1] * n[1] + r[k * 3 + 2] * n[2];
			memcpy(n, m, sizeof n);
		}
		if (flip_y)
			n[1] = -n[1];
		for (int k = 0; k < 3; k++)
			pl[k][i] = a > 0 ? (float)(packed ? v[k] : n[k]) : 0.0f;
		if (a > 0 && packed && flip_y)
			pl[1][i] = 1.0f - v[1];
		pl[3][i] = a;
		pl[4][i] = a > 0 ? 10.0f - (float)n[2] : 1e10f;
		pl[5][i] = (float)(i % w) / w;
		pl[6][i] = -(float)(i / w) / h;
		pl[7][i] = pl[4][i];
		pl[8][i] = pl[9][i] = pl[10][i] = a * 0.5f;
	}
	snprintf(names[0], sizeof names[0], "%s%sX", layer, layer[0] ? "." : "");
	snprintf(names[1], sizeof names[1], "%s%sY", layer, layer[0] ? "." : "");
	snprintf(names[2], sizeof names[2], "%s%sZ", layer, layer[0] ? "." : "");
	if (!layer[0]) {
		strcpy(names[0], "R");
		strcpy(names[1], "G");
		strcpy(names[2], "B");
	}
	for (int k = 0; k < 3; k++)
		ch[nch++] = (tx_chan){ names[k], half, pl[k] };
	if (strcmp(alpha, "none") != 0)
		ch[nch++] = (tx_chan){ alpha, half, pl[3] };
	nsplit = nch;	/* the normals' part ends here */
	if (strncmp(layer, "ViewLayer.", 10) == 0) {
		ch[nch++] = (tx_chan){ "ViewLayer.Depth.Z", 0, pl[4] };
		ch[nch++] = (tx_chan){ "ViewLayer.Combined.R", half, pl[8] };
		ch[nch++] = (tx_chan){ "ViewLayer.Combined.G", half, pl[9] };
		ch[nch++] = (tx_chan){ "ViewLayer.Combined.B", half, pl[10] };
	}
	if (position) {
		ch[nch++] = (tx_chan){ "ViewLayer.Position.X", 0, pl[5] };
		ch[nch++] = (tx_chan){ "ViewLayer.Position.Y", 0, pl[6] };
		ch[nch++] = (tx_chan){ "ViewLayer.Position.Z", 0, pl[7] };
	}
	if (dw[0] | dw[1] | dw[2] | dw[3]) {
		/* the window's pixels only, rows of the window's width */
		int ww = dw[2] - dw[0] + 1, wh = dw[3] - dw[1] + 1;

		if (dw[0] < 0 || dw[1] < 0 || dw[2] >= w || dw[3] >= h || ww < 1 ||
		    wh < 1)
			return usage();
		for (int k = 0; k < 12; k++)
			for (int y = 0; y < wh; y++)
				memmove(pl[k] + (size_t)y * ww,
					pl[k] + (size_t)(y + dw[1]) * w + dw[0],
					(size_t)ww * sizeof(float));
	}
	{
		tx_part p[2] = {
			{ NULL, ch, nch, { dw[0], dw[1], dw[2], dw[3] }, comp, tiled,
			  64, 64, 0 },
			{ "normals", ch, nsplit, { dw[0], dw[1], dw[2], dw[3] }, comp,
			  tiled, 64, 64, 0 },
		};

		if (split && nch > nsplit) {
			p[0].name = "other";
			p[0].ch = ch + nsplit;
			p[0].nch = nch - nsplit;
			rc = tx_write(out, w, h, p, 2);
		} else {
			rc = tx_write(out, w, h, p, 1);
		}
	}
	if (rc != 0)
		fprintf(stderr, "exrgen: %s: %s\n", out, exr_get_default_error_message(rc));
	for (int k = 0; k < 12; k++)
		free(pl[k]);
	lb_image_free(img);
	return rc != 0;
}
