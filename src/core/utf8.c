/* lb_utf8: the project's one way to make text valid UTF-8 (utf8.h). */
#include "utf8.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

size_t
lb_utf8_char_len(const char *str, size_t n)
{
	const unsigned char *s = (const unsigned char *)str;
	unsigned char c, lo = 0x80, hi = 0xBF;
	size_t len;

	if (n == 0)
		return 0;
	c = s[0];
	len = c < 0x80 ? 1 : c >= 0xC2 && c <= 0xDF ? 2 :
	      c >= 0xE0 && c <= 0xEF ? 3 : c >= 0xF0 && c <= 0xF4 ? 4 : 0;
	if (len == 0 || len > n)
		return 0;
	if (c == 0xE0)
		lo = 0xA0;	/* overlong */
	else if (c == 0xED)
		hi = 0x9F;	/* surrogates */
	else if (c == 0xF0)
		lo = 0x90;	/* overlong */
	else if (c == 0xF4)
		hi = 0x8F;	/* past U+10FFFF */
	for (size_t i = 1; i < len; i++)
		if (s[i] < (i == 1 ? lo : 0x80) || s[i] > (i == 1 ? hi : 0xBF))
			return 0;
	return len;
}

int
lb_utf8_valid(const char *s, size_t n)
{
	for (size_t i = 0; i < n;) {
		size_t len = lb_utf8_char_len(s + i, n - i);

		if (len == 0 || s[i] == '\0')
			return 0;
		i += len;
	}
	return 1;
}

size_t
lb_utf8_cut(const char *str, size_t n)
{
	const unsigned char *s = (const unsigned char *)str;
	size_t i = n, need;

	/* back over at most three continuation bytes to a lead byte */
	while (i > 0 && n - i < 3 && (s[i - 1] & 0xC0) == 0x80)
		i--;
	if (i == 0)
		return n;
	i--;
	need = s[i] >= 0xF0 ? 4 : s[i] >= 0xE0 ? 3 : 2;
	/* a lead byte whose character runs past n: cut before it (a byte
	 * that leads nothing is left to the cleaning) */
	return s[i] >= 0xC2 && s[i] <= 0xF4 && i + need > n ? i : n;
}

size_t
lb_utf8_clean(char *out, size_t cap, const char *src, size_t n)
{
	static const char hex[] = "0123456789abcdef";
	const unsigned char *s = (const unsigned char *)src;
	size_t o = 0;

	if (cap == 0)
		return 0;
	for (size_t i = 0; i < n && s[i] != '\0';) {
		size_t len = lb_utf8_char_len(src + i, n - i);

		if (len == 0) {		/* a byte of no character: shown */
			if (o + 4 >= cap)
				break;
			out[o++] = '\\';
			out[o++] = 'x';
			out[o++] = hex[s[i] >> 4];
			out[o++] = hex[s[i] & 15];
			i++;
			continue;
		}
		if (o + len >= cap)	/* cut on a character's boundary */
			break;
		memcpy(out + o, s + i, len);
		o += len;
		i += len;
	}
	out[o] = '\0';
	return o;
}

char *
lb_utf8_dup(const char *s)
{
	size_t n, cap;
	char *out;

	if (s == NULL)
		return NULL;
	n = strlen(s);
	if (lb_utf8_valid(s, n))
		return strdup(s);
	if (n > (SIZE_MAX - 1) / 4)
		return NULL;
	cap = 4 * n + 1;	/* every byte an escape at worst */
	if ((out = malloc(cap)) == NULL)
		return NULL;
	lb_utf8_clean(out, cap, s, n);
	return out;
}
