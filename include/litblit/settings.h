/* A job's settings: every key of the job document except its inputs (the
 * mode, the lighting, the method's parameters, the edits, the normal
 * maps' conventions, the output), with the documented defaults and
 * ranges (doc/api.md, "The job document"). */
#ifndef LITBLIT_SETTINGS_H
#define LITBLIT_SETTINGS_H

#include <stddef.h>

#include <litblit/report.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct lb_settings lb_settings;

/* Every setting at its default: multilayer mode, 32 frames at 24 fps, the
 * light swept from phi -30 to 30 degrees at theta 0, the paper's
 * parameters, the final layer, 8 bits. NULL when out of memory. */
lb_settings *lb_settings_new(void);

/* Settings from a job document (JSON, at most 1 MiB), as the litblit
 * command and litblitd read it: every key type- and range-checked,
 * unknown keys refused, defaults for the rest. The keys that name
 * inputs ("exemplar", "exemplar_normals", "normals", "guide.position")
 * are refused: the library takes its inputs as lb_exemplar and
 * lb_normals. NULL, with the report naming the key and what it accepts
 * ("params.k: must be an integer in 1..4096"). */
lb_settings *lb_settings_from_json(const char *json, size_t len,
				   lb_report *report);

/* A copy of the settings; NULL when out of memory. */
lb_settings *lb_settings_copy(const lb_settings *settings);

/* Set one setting by its job-document key ("params.k", "guide.space",
 * "lighting.theta[0]") or its litblit command flag ("k", "space"). value
 * is text, as on the command line: a number for a numeric setting
 * ("200", "0.03"), a name for a choice ("multilayer", "world"), names
 * separated by commas for a set ("final,base"). A key that is no setting,
 * or a value it does not accept, fails with LB_STATUS_INVALID and a
 * message naming the key and what it accepts; the settings are then as
 * they were. lb_settings_key lists the keys. */
lb_status lb_settings_set(lb_settings *settings, const char *key,
			  const char *value, lb_report *report);

/* lb_settings_set of a numeric setting, by number. */
lb_status lb_settings_set_number(lb_settings *settings, const char *key,
				 double value, lb_report *report);

/* The value of a setting as lb_settings_set takes it ("200", "world",
 * "final,base"), written into buf (cap bytes, always terminated when
 * cap > 0). LB_STATUS_OK; LB_STATUS_INVALID for a key that is no setting;
 * LB_STATUS_LIMIT when cap is too small (buf then holds what fits). */
lb_status lb_settings_get(const lb_settings *settings, const char *key,
			  char *buf, size_t cap, lb_report *report);

/* The settings as a complete job document (JSON, every default written
 * out, no inputs), which lb_settings_from_json reads back. A string to
 * release with free(); NULL when out of memory. */
char *lb_settings_to_json(const lb_settings *settings);

/* Key i (0-based) of the settings lb_settings_set takes, in the table's
 * order ("frames", "fps", ..., "layers"), NULL past the last: for a
 * program that lists or binds them. */
const char *lb_settings_key(size_t i);

/* A line of help about a key (what it does, as litblit render --help
 * says it), NULL for a key that is no setting. The string is the
 * library's and lasts as long as the library is loaded. */
const char *lb_settings_help(const char *key);

/* Free the settings; NULL is a no-op. */
void lb_settings_free(lb_settings *settings);

#ifdef __cplusplus
}
#endif

#endif
