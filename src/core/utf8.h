/* UTF-8 for every string that leaves litblit in a document or a log line:
 * error messages, a job's status, its events, the daemon's log, the
 * HTTP error answers. Text from outside (file names, EXR layer and
 * channel names, header and query values, token names) may hold any
 * bytes; JSON needs valid UTF-8 (jansson refuses anything else), so it
 * goes through lb_utf8_clean first. The policy, one for the project: a
 * byte that is not part of a whole, valid character (RFC 3629: no
 * overlong forms, no surrogates, nothing past U+10FFFF) is shown as the
 * four ASCII characters \xNN (its value in lowercase hex); text is cut
 * only between characters. Pure functions, no allocation but
 * lb_utf8_dup's. */
#ifndef LB_UTF8_H
#define LB_UTF8_H

#include <stddef.h>

/* The length of the valid UTF-8 character at s (at most n bytes), 1..4,
 * or 0 when the bytes there are not a whole, valid character. */
size_t lb_utf8_char_len(const char *s, size_t n);

/* 1 when s[0..n) is valid UTF-8 throughout, else 0. */
int lb_utf8_valid(const char *s, size_t n);

/* Where to cut s[0..n) (bytes that were cut at n already, as a bounded
 * snprintf leaves them) so it does not end inside a character: n, or
 * the start of the character that n splits. Reads only s[0..n). */
size_t lb_utf8_cut(const char *s, size_t n);

/* The one cleaning function: src[0..n) into out (cap bytes, cap >= 1),
 * always NUL-terminated, every byte outside a valid character as \xNN,
 * cut between characters (or escapes) when it does not fit. Returns the
 * bytes written (without the NUL). out and src must not overlap. A NUL
 * in src ends it. */
size_t lb_utf8_clean(char *out, size_t cap, const char *src, size_t n);

/* A cleaned copy of the string s, the caller's to free; NULL for NULL or
 * when out of memory. */
char *lb_utf8_dup(const char *s);

#endif
