/* The EXR file in memory as OpenEXRCore's source: reads, size, the
 * library's last message kept for our error; and opening a context on it.
 * Every other exr*.c builds on this one, which builds on none. */
#include "io/exr.h"

#include <stdio.h>
#include <string.h>

#include <openexr.h>

#include "io/exr_int.h"

static int64_t
src_read(exr_const_context_t ctxt, void *ud, void *buf, uint64_t sz,
	 uint64_t off, exr_stream_error_func_ptr_t error_cb)
{
	struct lb_exr_src *s = ud;

	(void)ctxt;
	(void)error_cb;
	if (off >= s->len)
		return 0;
	if (sz > s->len - off)
		sz = s->len - off;
	memcpy(buf, s->p + off, sz);
	return (int64_t)sz;
}

static int64_t
src_size(exr_const_context_t ctxt, void *ud)
{
	(void)ctxt;
	return (int64_t)((struct lb_exr_src *)ud)->len;
}

/* this thread's sink for the library's messages, NULL: the source's */
static _Thread_local char *msg_sink;

void
lb_exr_msg_sink(char *buf)
{
	msg_sink = buf;
}

static void
src_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
	void *ud = NULL;

	(void)code;
	if (msg_sink != NULL) {
		snprintf(msg_sink, sizeof ((struct lb_exr_src *)0)->msg, "%s", msg);
		return;
	}
	if (exr_get_user_data(ctxt, &ud) == EXR_ERR_SUCCESS && ud != NULL) {
		struct lb_exr_src *s = ud;

		snprintf(s->msg, sizeof s->msg, "%s", msg);
	}
}

/* An error of the library as ours: its message when it gave one. */
int
lb_exr_fail(lb_error *err, const struct lb_exr_src *s, exr_result_t rv,
	    const char *what)
{
	const char *msg = msg_sink != NULL ? msg_sink : s->msg;

	return lb_error_set(err, rv == EXR_ERR_OUT_OF_MEMORY ? LB_ENOMEM : LB_EFORMAT,
			    NULL, "OpenEXR %s: %s", what,
			    msg[0] ? msg : exr_get_default_error_message(rv));
}

int
lb_exr_open(struct lb_exr_src *s, const void *buf, size_t len,
	    exr_context_t *ctx, lb_error *err)
{
	exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
	exr_result_t rv;

	s->p = buf;
	s->len = len;
	s->msg[0] = '\0';
	if (!lb_exr_is(buf, len))
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "not an OpenEXR file (bad magic number)");
	init.user_data = s;
	init.read_fn = src_read;
	init.size_fn = src_size;
	init.error_handler_fn = src_error;
	init.max_image_width = LB_IMAGE_MAX_SIDE;
	init.max_image_height = LB_IMAGE_MAX_SIDE;
	init.max_tile_width = LB_IMAGE_MAX_SIDE;
	init.max_tile_height = LB_IMAGE_MAX_SIDE;
	init.flags = EXR_CONTEXT_FLAG_DISABLE_CHUNK_RECONSTRUCTION;
	rv = exr_start_read(ctx, "<memory>", &init);
	if (rv != EXR_ERR_SUCCESS) {
		exr_finish(ctx);
		return lb_exr_fail(err, s, rv, "header");
	}
	return 0;
}

int
lb_exr_is(const void *buf, size_t len)
{
	static const unsigned char magic[4] = { 0x76, 0x2f, 0x31, 0x01 };

	return buf != NULL && len >= 4 && memcmp(buf, magic, 4) == 0;
}
