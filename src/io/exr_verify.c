/* The check of an uploaded OpenEXR file: its header, that the file is
 * its header, offset tables and chunks and nothing else, and that every
 * chunk of every part decodes. */
#include "io/exr_int.h"

#include <stdlib.h>
#include <string.h>

#include "io/png.h"

/* Where the chunks of a file lie: each one's bytes, its own header
 * included, [start, end); and where the offset tables start. */
struct span {
	uint64_t start, end;
};

struct layout {
	uint64_t header;	/* where the offset tables start */
	struct span *chunk;	/* room for every chunk of every part */
	size_t nchunks, room;
};

static int
span_cmp(const void *a, const void *b)
{
	const struct span *x = a, *y = b;

	return x->start < y->start ? -1 : x->start > y->start;
}

static uint32_t
le32(const unsigned char *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
	       (uint32_t)p[3] << 24;
}

/* The end of the headers, read from the bytes (the library keeps no
 * offsets): after the magic and version, each header is attributes (name
 * NUL, type NUL, int32 size, value) up to a NUL; a multi-part file ends
 * its list of headers with an empty one. 0 when it does not parse, which
 * the library would have refused already. */
static uint64_t
headers_end(const struct lb_exr_src *s, int parts)
{
	uint64_t o = 8;
	int multipart = (s->p[5] & 0x10) != 0;	/* the version's flags */

	for (int h = 0; h < parts; h++) {
		for (;;) {
			int strings = 0;

			if (o >= s->len)
				return 0;
			if (s->p[o] == 0) {	/* end of this header */
				o++;
				break;
			}
			while (strings < 2 && o < s->len)
				if (s->p[o++] == 0)
					strings++;
			if (strings < 2 || s->len - o < 4)
				return 0;
			if (le32(s->p + o) > s->len - o - 4)
				return 0;
			o += 4 + (uint64_t)le32(s->p + o);
		}
	}
	if (multipart) {	/* the empty header closing the list */
		if (o >= s->len || s->p[o] != 0)
			return 0;
		o++;
	}
	return o;
}

/* Every chunk of part p, found through its offset table at *table. A
 * chunk starts with [its part,] y or tile x, y, level x, y, then its
 * packed size. */
static int
layout_part(exr_context_t ctx, const struct lb_exr_src *s, int p, int multipart,
	    uint64_t *table, struct layout *l, lb_error *err)
{
	exr_storage_t st;
	exr_result_t rv;
	int32_t count = 0;
	uint64_t head;

	if ((rv = exr_get_storage(ctx, p, &st)) != EXR_ERR_SUCCESS ||
	    (rv = exr_get_chunk_count(ctx, p, &count)) != EXR_ERR_SUCCESS)
		return lb_exr_fail(err, s, rv, "header");
	head = (multipart ? 4 : 0) + (st == EXR_STORAGE_TILED ? 20 : 8);
	if (count < 0 || (uint64_t)count > (s->len - *table) / 8)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "part %d: the offset table of %d chunks goes past the end of the file: a truncated or damaged OpenEXR file",
				    p, (int)count);
	for (int32_t i = 0; i < count; i++) {
		const unsigned char *e = s->p + *table + 8 * (uint64_t)i;
		uint64_t off = (uint64_t)le32(e) | (uint64_t)le32(e + 4) << 32, size;

		if (off > s->len || s->len - off < head ||
		    (size = le32(s->p + off + head - 4)) > s->len - off - head)
			return lb_error_set(err, LB_EFORMAT, NULL,
					    "part %d: chunk %d (at byte %llu) lies outside the file (%zu bytes): a truncated or damaged OpenEXR file",
					    p, (int)i, (unsigned long long)off, s->len);
		if (l->nchunks == l->room)	/* counted in check_layout */
			return lb_error_set(err, LB_EINTERNAL, NULL,
					    "EXR layout: more chunks than counted");
		l->chunk[l->nchunks].start = off;
		l->chunk[l->nchunks++].end = off + head + size;
	}
	*table += 8 * (uint64_t)count;
	return 0;
}

/* The file is its header, offset tables and chunks, one after the other:
 * no more than LB_EXR_MAX_SLACK bytes after the last chunk or between
 * any two, none that two chunks share, and a header no larger than
 * LB_EXR_MAX_HEADER_BYTES. */
static int
check_layout(exr_context_t ctx, const struct lb_exr_src *s, int parts,
	     lb_error *err)
{
	struct layout l;
	uint64_t table, gap = 0, end;
	int rc = -1;

	memset(&l, 0, sizeof l);
	l.header = table = headers_end(s, parts);
	if (table == 0)
		return lb_error_set(err, LB_EFORMAT, NULL, "the header does not parse");
	if (l.header > LB_EXR_MAX_HEADER_BYTES)
		return lb_error_set(err, LB_EFORMAT, "exr.header",
				    "the header takes %llu bytes, more than the %zu allowed",
				    (unsigned long long)l.header, LB_EXR_MAX_HEADER_BYTES);
	for (int p = 0; p < parts; p++) {
		int32_t n = 0;

		if (exr_get_chunk_count(ctx, p, &n) == EXR_ERR_SUCCESS && n > 0)
			l.room += (size_t)n;
	}
	/* each has an 8-byte entry in the file's tables */
	if (l.room > s->len / 8)
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "the parts have %zu chunks, more than a %zu-byte file can index",
				    l.room, s->len);
	if (l.room == 0)
		return 0;
	l.chunk = malloc(l.room * sizeof *l.chunk);
	if (l.chunk == NULL)
		return lb_error_nomem(err, "EXR chunk list");
	for (int p = 0; p < parts; p++)
		if (layout_part(ctx, s, p, (s->p[5] & 0x10) != 0, &table, &l,
				err) != 0)
			goto out;
	qsort(l.chunk, l.nchunks, sizeof *l.chunk, span_cmp);
	end = table;
	for (size_t i = 0; i < l.nchunks; i++) {
		if (l.chunk[i].start < end) {
			lb_error_set(err, LB_EFORMAT, NULL,
				     "a chunk at byte %llu overlaps %s (which ends at byte %llu)",
				     (unsigned long long)l.chunk[i].start,
				     i == 0 ? "the offset tables" : "another chunk",
				     (unsigned long long)end);
			goto out;
		}
		gap += l.chunk[i].start - end;
		end = l.chunk[i].end;
	}
	if (s->len - end > LB_EXR_MAX_SLACK) {
		lb_error_set(err, LB_EFORMAT, "exr.trailing",
			     "%llu bytes follow the last chunk, which ends at byte %llu of %zu; an OpenEXR file ends with its pixels",
			     (unsigned long long)(s->len - end),
			     (unsigned long long)end, s->len);
		goto out;
	}
	if (gap > LB_EXR_MAX_SLACK) {
		lb_error_set(err, LB_EFORMAT, "exr.trailing",
			     "%llu bytes between the chunks belong to none of them",
			     (unsigned long long)gap);
		goto out;
	}
	rc = 0;
out:
	free(l.chunk);
	return rc;
}

static void
put_nothing(void *ctx, int thread, int y, const float *row)
{
	(void)ctx;
	(void)thread;
	(void)y;
	(void)row;
}

int
lb_exr_verify(const void *buf, size_t len, uint64_t max_pixels,
	      lb_exr_info *info, lb_error *err)
{
	return lb_exr_verify_until(buf, len, max_pixels, NULL, info, err);
}

int
lb_exr_verify_until(const void *buf, size_t len, uint64_t max_pixels,
		    const lb_cancel *stop, lb_exr_info *info, lb_error *err)
{
	exr_context_t ctx = NULL;
	struct lb_exr_src s;
	lb_exr_info tmp;
	int rc = -1;

	if (info == NULL)
		info = &tmp;
	memset(info, 0, sizeof *info);
	if (max_pixels == 0)
		max_pixels = LB_PNG_DEFAULT_MAX_PIXELS;
	if (lb_exr_open(&s, buf, len, &ctx, err) != 0)
		return -1;
	if (lb_exr_check_header(ctx, &s, max_pixels, -1, info, err) != 0 ||
	    check_layout(ctx, &s, info->parts, err) != 0)
		goto out;
	for (int p = 0; p < info->parts; p++) {
		const exr_attr_chlist_t *cl = NULL;
		struct lb_exr_rows r;

		memset(&r, 0, sizeof r);
		exr_get_channels(ctx, p, &cl);
		r.ctx = ctx;
		r.s = &s;
		r.part = p;
		/* every chunk read and decompressed, nothing unpacked */
		r.c = 1;
		r.want[0] = 0;
		r.check_only = 1;
		r.stop = stop;
		r.put = put_nothing;
		if (cl == NULL || cl->num_channels == 0)
			continue;
		if (lb_exr_decode_rows(&r, err) != 0)
			goto out;
	}
	rc = 0;
out:
	exr_finish(&ctx);
	return rc;
}

