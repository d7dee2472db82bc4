/* The checks of a job's inputs: pure functions over decoded pixels. */
#include "inspect.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

int
lb_inspect_alpha(const lb_guide_stats *st)
{
	if (st->fringe < LB_INSPECT_MIN_FRINGE)
		return 0;
	return (double)st->fit[1] >= 0.5 * st->fringe &&
	       st->fit[1] >= 2.0 * st->fit[0];
}

double
lb_inspect_off_unit(const lb_guide *g)
{
	if (g->stats.covered < LB_INSPECT_MIN_PIXELS)
		return 0;
	return (double)g->stats.off_unit / g->stats.covered;
}

/* Appends one line to buf (a "\n" before all but the first). */
static void
add_line(char *buf, size_t size, int *n, const char *line)
{
	size_t used = strlen(buf);
	int r = snprintf(buf + used, size - used, "%s%s", *n > 0 ? "\n" : "",
			 line);

	if (r < 0 || (size_t)r >= size - used)
		buf[used] = '\0';	/* no room: the line is left out */
	else
		(*n)++;
}

int
lb_inspect_map_warnings(const lb_guide *g, char *buf, size_t size)
{
	double off = lb_inspect_off_unit(g);
	char line[512];
	int n = 0;

	if (size == 0)
		return 0;
	buf[0] = '\0';
	if (off > LB_INSPECT_OFF_UNIT_SHARE) {
		snprintf(line, sizeof line,
			 "%.0f %% of its covered pixels decode to vectors whose length is off 1 by more than %.1f (a normal map has unit normals, at most %.0f %% off): it looks like a photograph or an exemplar, not a normal map (check the inputs, guide.encoding)",
			 100.0 * off, LB_GUIDE_UNIT_TOL,
			 100.0 * LB_INSPECT_OFF_UNIT_SHARE);
		add_line(buf, size, &n, line);
	}
	return n;
}

/* The corners' colour: per channel the median of the four corner pixels
 * (a corner the painting reaches is outvoted). */
static void
corner_colour(const lb_image *ex, float bg[4])
{
	const size_t c = (size_t)ex->c, w = (size_t)ex->w, h = (size_t)ex->h;
	const float *p[4] = { ex->px, ex->px + (w - 1) * c,
			      ex->px + (h - 1) * w * c,
			      ex->px + ((h - 1) * w + w - 1) * c };

	for (size_t k = 0; k < c && k < 4; k++) {
		float v[4];

		for (int i = 0; i < 4; i++)
			v[i] = p[i][k];
		for (int i = 1; i < 4; i++)	/* sort four */
			for (int j = i; j > 0 && v[j - 1] > v[j]; j--) {
				float t = v[j];

				v[j] = v[j - 1];
				v[j - 1] = t;
			}
		bg[k] = 0.5f * (v[1] + v[2]);
	}
}

void
lb_inspect_exemplar(const lb_image *ex, lb_inspect_exemplar_info *out)
{
	size_t in = 0, in_painted = 0, outside = 0, out_painted = 0, unit = 0;
	float bg[4] = { 0, 0, 0, 0 };

	memset(out, 0, sizeof *out);
	out->w = ex->w;
	out->h = ex->h;
	out->by_alpha = ex->c == 4 || ex->c == 2;
	if (!out->by_alpha)
		corner_colour(ex, bg);
	for (int y = 0; y < ex->h; y++)
		for (int x = 0; x < ex->w; x++) {
			const float *p = ex->px + ((size_t)y * ex->w + x) * ex->c;
			double u = (x + 0.5) / ex->w * 2.0 - 1.0;
			double v = (y + 0.5) / ex->h * 2.0 - 1.0;
			int inside = u * u + v * v <= 1.0, painted = 0;

			if (out->by_alpha) {
				painted = p[ex->c - 1] > 0.5f;
			} else {
				for (int k = 0; k < ex->c; k++)
					if (fabsf(p[k] - bg[k]) > 0.1f)
						painted = 1;
			}
			if (!inside) {
				outside++;
				out_painted += (size_t)painted;
				continue;
			}
			in++;
			if (!painted)
				continue;
			in_painted++;
			if (ex->c >= 3) {
				double len = 0;

				for (int k = 0; k < 3; k++)
					len += (2.0 * p[k] - 1.0) * (2.0 * p[k] - 1.0);
				if (fabs(sqrt(len) - 1.0) <= LB_GUIDE_UNIT_TOL)
					unit++;
			}
		}
	out->disc_painted = in > 0 ? (double)in_painted / in : 0;
	out->out_painted = outside > 0 ? (double)out_painted / outside : 0;
	out->unit_share = in_painted > 0 ? (double)unit / in_painted : 0;
}

int
lb_inspect_exemplar_warnings(const lb_image *ex, char *buf, size_t size)
{
	lb_inspect_exemplar_info in;
	char line[512];
	int n = 0;

	if (size == 0)
		return 0;
	buf[0] = '\0';
	lb_inspect_exemplar(ex, &in);
	if (in.w != in.h) {
		snprintf(line, sizeof line,
			 "it is %dx%d: a lit sphere is square (its sphere is read as the inscribed ellipse, squeezed)",
			 in.w, in.h);
		add_line(buf, size, &n, line);
	}
	if ((size_t)in.w * in.h >= LB_INSPECT_MIN_PIXELS &&
	    (in.disc_painted < LB_INSPECT_DISC_IN ||
	     in.out_painted > LB_INSPECT_DISC_OUT)) {
		snprintf(line, sizeof line,
			 "its painted area (%s) is not the inscribed disc: %.0f %% of the disc and %.0f %% of the pixels outside it are painted (a lit sphere paints at least %.0f %% of the disc and at most %.0f %% outside it)",
			 in.by_alpha ? "alpha above 0.5" : "pixels unlike the corners",
			 100.0 * in.disc_painted, 100.0 * in.out_painted,
			 100.0 * LB_INSPECT_DISC_IN, 100.0 * LB_INSPECT_DISC_OUT);
		add_line(buf, size, &n, line);
	}
	if ((size_t)in.w * in.h >= LB_INSPECT_MIN_PIXELS &&
	    in.unit_share > LB_INSPECT_EX_UNIT_SHARE) {
		snprintf(line, sizeof line,
			 "it looks like a normal map: %.0f %% of its painted pixels are unit normals packed as n*0.5+0.5 (a painted sphere has at most %.0f %%): are the exemplar and the normal map swapped?",
			 100.0 * in.unit_share, 100.0 * LB_INSPECT_EX_UNIT_SHARE);
		add_line(buf, size, &n, line);
	}
	return n;
}
