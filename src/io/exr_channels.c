/* Which channels of an OpenEXR file a decode reads: the layer (named, or
 * the first normal-looking one), its three components and its alpha, and
 * the list of layers for the message when there is none. */
#include "io/exr_int.h"

#include <stdio.h>
#include <string.h>

#include "core/utf8.h"

static const char *
chan_name(const exr_attr_chlist_t *cl, int i)
{
	return cl->entries[i].name.str;
}

static int
find_chan(const exr_attr_chlist_t *cl, const char *name)
{
	for (int i = 0; i < cl->num_channels; i++)
		if (strcmp(chan_name(cl, i), name) == 0)
			return i;
	return -1;
}

/* Channels `prefix`.X/Y/Z (or R/G/B, either case; bare names for "") of
 * one part into idx; 0 when all three are there. */
static int
find_xyz(const exr_attr_chlist_t *cl, const char *prefix, int idx[3])
{
	static const char *const sets[][3] = {
		{ "X", "Y", "Z" }, { "R", "G", "B" },
		{ "x", "y", "z" }, { "r", "g", "b" }
	};
	char name[LB_EXR_NAME_MAX + 4];

	for (size_t s = 0; s < sizeof sets / sizeof sets[0]; s++) {
		int k;

		for (k = 0; k < 3; k++) {
			snprintf(name, sizeof name, "%s%s%s", prefix,
				 prefix[0] ? "." : "", sets[s][k]);
			if ((idx[k] = find_chan(cl, name)) < 0)
				break;
		}
		if (k == 3)
			return 0;
	}
	return -1;
}

/* The layer of channel i: its name up to the last '.', "" for none. */
static size_t
layer_of(const char *chan)
{
	const char *dot = strrchr(chan, '.');

	return dot != NULL ? (size_t)(dot - chan) : 0;
}

enum match { MATCH_ANY, MATCH_EXACT, MATCH_SUFFIX };

/* Whether `layer` (n bytes) is `want` (EXACT), ends in ".want" (SUFFIX:
 * a view layer's), or either. */
static int
layer_matches(const char *layer, size_t n, const char *want, enum match m)
{
	size_t w = strlen(want);

	if (m != MATCH_SUFFIX && n == w && memcmp(layer, want, n) == 0)
		return 1;
	return m != MATCH_EXACT && n > w && layer[n - w - 1] == '.' &&
	       memcmp(layer + n - w, want, w) == 0;
}

/* The first layer (in channel order, part by part) that matches `want`
 * ("" = plain R, G, B) and has three components; 0 when found. A part
 * whose name matches takes its bare channels too. */
static int
choose_layer(exr_context_t ctx, int parts, const char *want, enum match m,
	     struct lb_exr_choice *c)
{
	for (int p = 0; p < parts; p++) {
		const exr_attr_chlist_t *cl = NULL;
		const char *pname = NULL;

		if (exr_get_channels(ctx, p, &cl) != EXR_ERR_SUCCESS || cl == NULL)
			continue;
		if (want[0] == '\0') {
			if (find_xyz(cl, "", c->xyz) == 0)
				goto found_bare;
			continue;
		}
		for (int i = 0; i < cl->num_channels; i++) {
			const char *name = chan_name(cl, i);
			size_t n = layer_of(name);

			if (n == 0 || n >= LB_EXR_NAME_MAX ||
			    !layer_matches(name, n, want, m))
				continue;
			memcpy(c->layer, name, n);
			c->layer[n] = '\0';
			if (find_xyz(cl, c->layer, c->xyz) == 0) {
				c->part = p;
				return 0;
			}
		}
		if (exr_get_name(ctx, p, &pname) == EXR_ERR_SUCCESS &&
		    pname != NULL && layer_matches(pname, strlen(pname), want, m) &&
		    find_xyz(cl, "", c->xyz) == 0)
			goto found_bare;
		continue;
found_bare:
		c->part = p;
		c->layer[0] = '\0';
		return 0;
	}
	return -1;
}

/* Alpha of the chosen layer: <layer>.A, <view layer>.Combined.A, A. */
static void
choose_alpha(const exr_attr_chlist_t *cl, struct lb_exr_choice *c)
{
	char name[LB_EXR_NAME_MAX * 2];
	size_t vl = layer_of(c->layer);

	c->alpha = -1;
	if (c->layer[0] != '\0') {
		snprintf(name, sizeof name, "%s.A", c->layer);
		if ((c->alpha = find_chan(cl, name)) >= 0)
			return;
		snprintf(name, sizeof name, "%.*s%sCombined.A", (int)vl, c->layer,
			 vl > 0 ? "." : "");
		if ((c->alpha = find_chan(cl, name)) >= 0)
			return;
	}
	c->alpha = find_chan(cl, "A");
}

/* "a, b, c": the distinct layers of every part (bare channel names for
 * channels outside a layer), for the message of a missing one. */
static void
list_layers(exr_context_t ctx, int parts, char *buf, size_t size)
{
	size_t used = 0;

	buf[0] = '\0';
	for (int p = 0; p < parts; p++) {
		const exr_attr_chlist_t *cl = NULL;

		if (exr_get_channels(ctx, p, &cl) != EXR_ERR_SUCCESS || cl == NULL)
			continue;
		for (int i = 0; i < cl->num_channels; i++) {
			const char *name = chan_name(cl, i);
			size_t n = layer_of(name);
			char item[LB_EXR_NAME_MAX + 2];
			int r;

			if (n == 0)
				n = strlen(name);
			snprintf(item, sizeof item, "%.*s", (int)n, name);
			/* listed already? the channels of a layer are adjacent */
			if (i > 0) {
				const char *prev = chan_name(cl, i - 1);
				size_t pn = layer_of(prev);

				if (pn == 0)
					pn = strlen(prev);
				if (pn == n && memcmp(prev, name, n) == 0)
					continue;
			}
			r = snprintf(buf + used, size - used, "%s%s",
				     used > 0 ? ", " : "", item);
			if (r < 0 || (size_t)r >= size - used) {
				if (size >= 4)	/* cut between characters */
					memcpy(buf + lb_utf8_cut(buf, size - 4), "...", 4);
				return;
			}
			used += (size_t)r;
		}
	}
}

/* The layer `layer` names (NULL or "": the first of autos[]) into *c; the
 * message of a missing one lists the file's layers. */
static int
find_layer(exr_context_t ctx, int parts, const char *layer,
	   struct lb_exr_choice *c, lb_error *err)
{
	static const struct {
		const char *name;
		enum match m;
	} autos[] = {
		{ "Normal", MATCH_SUFFIX }, { "Normal", MATCH_EXACT },
		{ "N", MATCH_EXACT }, { "", MATCH_EXACT }
	};
	int found = -1;

	if (layer != NULL && layer[0] != '\0') {
		found = choose_layer(ctx, parts, layer, MATCH_ANY, c);
	} else {
		for (size_t i = 0; found != 0 && i < sizeof autos / sizeof autos[0]; i++)
			found = choose_layer(ctx, parts, autos[i].name,
					     autos[i].m, c);
	}
	if (found != 0) {
		char list[LB_ERROR_MSG_MAX / 2];

		list_layers(ctx, parts, list, sizeof list);
		if (layer != NULL && layer[0] != '\0')
			return lb_error_set(err, LB_EFORMAT, "guide.layer",
					    "no layer \"%s\" (layers: %s)", layer, list);
		return lb_error_set(err, LB_EFORMAT, "guide.layer",
				    "no normal layer (*.Normal, Normal, N or R,G,B; layers: %s); name one in guide.layer",
				    list);
	}
	return 0;
}

/* The chosen components as normals need them (half or float, full
 * resolution), their names into info; the alpha kept only when it is a
 * coverage. */
static int
check_components(const exr_attr_chlist_t *cl, struct lb_exr_choice *c,
		 lb_exr_info *info, lb_error *err)
{
	for (int k = 0; k < 3; k++) {
		const exr_attr_chlist_entry_t *e = &cl->entries[c->xyz[k]];

		if (e->pixel_type == EXR_PIXEL_UINT)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "channel %s holds 32-bit integers; normals need half or float channels",
					    e->name.str);
		if (e->x_sampling != 1 || e->y_sampling != 1)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "channel %s is subsampled (%dx%d)",
					    e->name.str, e->x_sampling, e->y_sampling);
		snprintf(info->chan[k], sizeof info->chan[k], "%s", e->name.str);
	}
	choose_alpha(cl, c);
	if (c->alpha >= 0) {
		const exr_attr_chlist_entry_t *e = &cl->entries[c->alpha];

		if (e->pixel_type == EXR_PIXEL_UINT || e->x_sampling != 1 ||
		    e->y_sampling != 1)
			c->alpha = -1;	/* not a coverage: ignore it */
		else
			snprintf(info->alpha, sizeof info->alpha, "%s", e->name.str);
	}
	return 0;
}

/* The image is the chosen part's display window (parts may differ). */
static int
display_size(exr_context_t ctx, int part, uint64_t max_pixels,
	     lb_exr_info *info, lb_error *err)
{
	exr_attr_box2i_t disp;
	uint64_t w, h;

	if (exr_get_display_window(ctx, part, &disp) != EXR_ERR_SUCCESS ||
	    disp.max.x < disp.min.x || disp.max.y < disp.min.y)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "part %d has no display window", part);
	w = (uint64_t)((int64_t)disp.max.x - disp.min.x + 1);
	h = (uint64_t)((int64_t)disp.max.y - disp.min.y + 1);
	if (w > LB_IMAGE_MAX_SIDE || h > LB_IMAGE_MAX_SIDE ||
	    w * h > max_pixels)
		return lb_error_set(err, LB_ELIMIT, NULL,
				    "image is %llux%llu, over the limit of %llu pixels",
				    (unsigned long long)w, (unsigned long long)h,
				    (unsigned long long)max_pixels);
	info->w = (int)w;
	info->h = (int)h;
	return 0;
}

int
lb_exr_choose(exr_context_t ctx, const struct lb_exr_src *s,
	      uint64_t max_pixels, const char *layer, struct lb_exr_choice *c,
	      lb_exr_info *info, lb_error *err)
{
	const exr_attr_chlist_t *cl = NULL;
	exr_storage_t st;

	memset(info, 0, sizeof *info);
	memset(c, 0, sizeof *c);
	if (lb_exr_check_header(ctx, s, max_pixels, -1, info, err) != 0 ||
	    find_layer(ctx, info->parts, layer, c, err) != 0)
		return -1;
	exr_get_channels(ctx, c->part, &cl);
	if (check_components(cl, c, info, err) != 0 ||
	    display_size(ctx, c->part, max_pixels, info, err) != 0)
		return -1;
	exr_get_storage(ctx, c->part, &st);
	info->part = c->part;
	info->tiled = st == EXR_STORAGE_TILED;
	snprintf(info->layer, sizeof info->layer, "%s", c->layer);
	return 0;
}
