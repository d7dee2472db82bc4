/* Sampling of exemplar layers at continuous lit-sphere coordinates. */
#include "litsphere.h"

#include <math.h>

static inline int
clampi(int v, int hi)
{
	return v < 0 ? 0 : v > hi ? hi : v;
}

void
lb_sample3_bilinear(const lb_image *img, float u, float v, float rgb[3])
{
	const int W = img->w, H = img->h;
	float fu = u - 0.5f, fv = v - 0.5f;
	float x0f, y0f;

	if (!(fu == fu))
		fu = 0.0f;
	if (!(fv == fv))
		fv = 0.0f;
	if (fu < -1.0f)
		fu = -1.0f;
	if (fv < -1.0f)
		fv = -1.0f;
	if (fu > (float)W)
		fu = (float)W;
	if (fv > (float)H)
		fv = (float)H;
	x0f = floorf(fu);
	y0f = floorf(fv);

	int x0 = (int)x0f, y0 = (int)y0f;
	float ax = fu - x0f, ay = fv - y0f;
	int xa = clampi(x0, W - 1), xb = clampi(x0 + 1, W - 1);
	int ya = clampi(y0, H - 1), yb = clampi(y0 + 1, H - 1);
	const float *p00 = img->px + ((size_t)ya * W + xa) * 3;
	const float *p10 = img->px + ((size_t)ya * W + xb) * 3;
	const float *p01 = img->px + ((size_t)yb * W + xa) * 3;
	const float *p11 = img->px + ((size_t)yb * W + xb) * 3;

	for (int ch = 0; ch < 3; ch++) {
		float top = p00[ch] + ax * (p10[ch] - p00[ch]);
		float bot = p01[ch] + ax * (p11[ch] - p01[ch]);

		rgb[ch] = top + ay * (bot - top);
	}
}
