/* The state dir's names: asset ids and digests checked character by
 * character, and paths formatted into fixed buffers, for every file of
 * the store. Calls nothing else of the store. */
#include <config.h>

#include "server/store/store.h"
#include "server/store/store_int.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

int
lbd_store_fmt_path(char *buf, size_t cap, const char *fmt, ...)
{
	va_list ap;
	int n;

	va_start(ap, fmt);
	n = vsnprintf(buf, cap, fmt, ap);
	va_end(ap);
	return n < 0 || (size_t)n >= cap ? -1 : 0;
}

int
lbd_store_hex_ok(const char *s, size_t n)
{
	for (size_t i = 0; i < n; i++) {
		char c = s[i];

		if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f')))
			return 0;
	}
	return 1;
}

int
lbd_store_asset_id_ok(const char *id)
{
	return id != NULL && strlen(id) == LBD_ASSET_ID_LEN &&
	       memcmp(id, ASSET_PREFIX, ASSET_PREFIX_LEN) == 0 &&
	       lbd_store_hex_ok(id + ASSET_PREFIX_LEN, HEX_LEN);
}

int
lbd_store_asset_file(const lbd_store *s, const char *hex, char *path,
		     size_t cap)
{
	return lbd_store_fmt_path(path, cap, "%s/%s.png", s->assets, hex);
}

int
lbd_store_cmp_str(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}
