/* core/utf8.h, the one UTF-8 cleaning, and lb_error's use of it: which
 * bytes are characters, where a cut falls, what a stray byte becomes, and
 * that an error message stays valid UTF-8 cut between characters
 * (issue 23, finding 3). */
#include "testutil.h"

#include "core/utf8.h"

/* "日" is E6 97 A5; "é" C3 A9; "😀" F0 9F 98 80. */
#define NICHI "\xe6\x97\xa5"

static void
test_char_len(void **state)
{
	(void)state;
	assert_int_equal(lb_utf8_char_len("a", 1), 1);
	assert_int_equal(lb_utf8_char_len("\xc3\xa9", 2), 2);
	assert_int_equal(lb_utf8_char_len(NICHI, 3), 3);
	assert_int_equal(lb_utf8_char_len("\xf0\x9f\x98\x80", 4), 4);
	assert_int_equal(lb_utf8_char_len(NICHI, 2), 0);	/* cut */
	assert_int_equal(lb_utf8_char_len("\x97\xa5", 2), 0);	/* no lead */
	assert_int_equal(lb_utf8_char_len("\xc0\x80", 2), 0);	/* overlong */
	assert_int_equal(lb_utf8_char_len("\xe0\x80\x80", 3), 0);
	assert_int_equal(lb_utf8_char_len("\xf0\x80\x80\x80", 4), 0);
	assert_int_equal(lb_utf8_char_len("\xed\xa0\x80", 3), 0); /* surrogate */
	assert_int_equal(lb_utf8_char_len("\xf4\x90\x80\x80", 4), 0); /* > 10FFFF */
	assert_int_equal(lb_utf8_char_len("\xf5\x80\x80\x80", 4), 0);
	assert_int_equal(lb_utf8_char_len("\xff", 1), 0);
	assert_int_equal(lb_utf8_char_len("", 0), 0);
}

static void
test_valid(void **state)
{
	(void)state;
	assert_true(lb_utf8_valid("", 0));
	assert_true(lb_utf8_valid("layers: " NICHI "本", 14));
	assert_false(lb_utf8_valid("layers: " NICHI "\xe6\x9c", 13));
	assert_false(lb_utf8_valid("a\xffz", 3));
}

/* Every cut of "a日b" that splits 日 falls before it. */
static void
test_cut(void **state)
{
	const char *s = "a" NICHI "b";

	(void)state;
	assert_int_equal(lb_utf8_cut(s, 0), 0);
	assert_int_equal(lb_utf8_cut(s, 1), 1);
	assert_int_equal(lb_utf8_cut(s, 2), 1);
	assert_int_equal(lb_utf8_cut(s, 3), 1);
	assert_int_equal(lb_utf8_cut(s, 4), 4);
	assert_int_equal(lb_utf8_cut(s, 5), 5);
	assert_int_equal(lb_utf8_cut("\xf0\x9f\x98\x80", 3), 0);
	/* stray bytes are left to the cleaning */
	assert_int_equal(lb_utf8_cut("a\x97\x97\x97\x97", 5), 5);
}

static void
test_clean(void **state)
{
	char out[64];

	(void)state;
	assert_int_equal(lb_utf8_clean(out, sizeof out, "plain", 5), 5);
	assert_string_equal(out, "plain");
	lb_utf8_clean(out, sizeof out, "a\xff" NICHI "\xe6\x97", 7);
	assert_string_equal(out, "a\\xff" NICHI "\\xe6\\x97");
	lb_utf8_clean(out, sizeof out, "\xed\xa0\x80", 3);
	assert_string_equal(out, "\\xed\\xa0\\x80");
	/* a NUL ends the input */
	assert_int_equal(lb_utf8_clean(out, sizeof out, "ab\0cd", 5), 2);
	/* too long: cut between characters (or escapes), never inside */
	assert_int_equal(lb_utf8_clean(out, 6, "a" NICHI NICHI, 7), 4);
	assert_string_equal(out, "a" NICHI);
	assert_int_equal(lb_utf8_clean(out, 5, "ab\xff", 3), 2);
	assert_string_equal(out, "ab");
	assert_int_equal(lb_utf8_clean(out, 1, "abc", 3), 0);
	assert_string_equal(out, "");
}

static void
test_dup(void **state)
{
	char *d;

	(void)state;
	assert_null(lb_utf8_dup(NULL));
	d = lb_utf8_dup("ok " NICHI);
	assert_string_equal(d, "ok " NICHI);
	free(d);
	d = lb_utf8_dup("\xff\xfe");
	assert_string_equal(d, "\\xff\\xfe");
	free(d);
}

/* Whether s is a byte prefix of full. */
static int
is_prefix(const char *s, const char *full)
{
	return strncmp(s, full, strlen(s)) == 0;
}

/* lb_error_set of a message longer than its slot, in characters of 3
 * bytes at every alignment: valid, as long as fits, a prefix. */
static void
test_error_cut(void **state)
{
	char big[2 * LB_ERROR_MSG_MAX];

	(void)state;
	for (int pad = 0; pad < 3; pad++) {
		lb_error err;
		size_t n = 0, len;

		memset(big, 'x', (size_t)pad);
		n = (size_t)pad;
		while (n + 3 < sizeof big) {
			memcpy(big + n, NICHI, 3);
			n += 3;
		}
		big[n] = '\0';
		lb_error_clear(&err);
		lb_error_set(&err, LB_EFORMAT, NULL, "%s", big);
		len = strlen(err.msg);
		assert_true(lb_utf8_valid(err.msg, len));
		assert_true(len >= LB_ERROR_MSG_MAX - 3 && len < LB_ERROR_MSG_MAX);
		assert_true(is_prefix(err.msg, big));
		/* a path before it: the same */
		lb_error_prefix(&err, "%s: ", "x" NICHI);
		len = strlen(err.msg);
		assert_true(lb_utf8_valid(err.msg, len));
		assert_true(len >= LB_ERROR_MSG_MAX - 3);
		assert_true(strncmp(err.msg, "x" NICHI ": ", 6) == 0);
	}
}

/* Bytes from outside in a message, a path and a field come out escaped. */
static void
test_error_escapes(void **state)
{
	lb_error err;

	(void)state;
	lb_error_clear(&err);
	lb_error_set(&err, LB_EFORMAT, "guide.\xff", "no layer \"%s\"",
		     "N\xe6\x97");
	assert_string_equal(err.msg, "no layer \"N\\xe6\\x97\"");
	assert_string_equal(err.field, "guide.\\xff");
	lb_error_name_file(&err, "/tmp/\xc3(", LB_PATH_QUOTED);
	assert_string_equal(err.msg, "'/tmp/\\xc3(': no layer \"N\\xe6\\x97\"");
	assert_int_equal(err.code, LB_EFORMAT);
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_char_len),
		cmocka_unit_test(test_valid),
		cmocka_unit_test(test_cut),
		cmocka_unit_test(test_clean),
		cmocka_unit_test(test_dup),
		cmocka_unit_test(test_error_cut),
		cmocka_unit_test(test_error_escapes),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
