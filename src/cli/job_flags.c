/* The job from its file and the flags that edit its lists and compound
 * values: -n and --position (a file or a printf pattern), --camera,
 * --theta/--phi A:B, --local X,Y,R,S. Compound values go through the job
 * parser (io/job.h), so their ranges and messages are the job document's.
 * Each function prints its own message. */
#include "config.h"

#include "cli/job_flags.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"
#include "cli/inputs.h"
#include "cli/parse.h"
#include "cli/report.h"
#include "io/file.h"
#include "io/job.h"

/* Append `path` (taken) to a list of references. */
static int
add_ref(char ***list, int *n, const char *what, char *path)
{
	char **nl;

	if (*n >= LB_MAX_NORMALS) {
		free(path);
		lb_cli_err("%s: at most %d files", what, LB_MAX_NORMALS);
		return LB_EXIT_USAGE;
	}
	nl = realloc(*list, ((size_t)*n + 1) * sizeof *nl);
	if (nl == NULL) {
		free(path);
		lb_cli_err("out of memory");
		return LB_EXIT_FAIL;
	}
	*list = nl;
	(*list)[(*n)++] = path;
	return LB_CLI_CONTINUE;
}

/* -n / --position: the first flag replaces what the job file listed, later
 * ones add to it; a printf pattern adds the files it names. */
int
lb_cli_apply_refs(char ***list, int *n_out, int *from_flags,
		  const char *what, const char *arg)
{
	lb_error err;
	char **names;
	int n, rc = LB_CLI_CONTINUE;

	if (!*from_flags) {
		for (int i = 0; i < *n_out; i++)
			free((*list)[i]);
		free(*list);
		*list = NULL;
		*n_out = 0;
		*from_flags = 1;
	}
	if (!lb_cli_is_pattern(arg) || lb_cli_file_exists(arg)) {
		char *p = strdup(arg);

		if (p == NULL) {
			lb_cli_err("out of memory");
			return LB_EXIT_FAIL;
		}
		return add_ref(list, n_out, what, p);
	}
	lb_error_clear(&err);
	if (lb_cli_expand_pattern(arg, &names, &n, &err) < 0) {
		lb_cli_err("%s", err.msg);
		return err.code == LB_ENOMEM ? LB_EXIT_FAIL : LB_EXIT_USAGE;
	}
	for (int i = 0; i < n; i++) {
		if (rc == LB_CLI_CONTINUE)
			rc = add_ref(list, n_out, what, names[i]);
		else
			free(names[i]);
	}
	free(names);
	return rc;
}

/* The matrix or matrices of FILE.json (--`flag`) parsed by the job parser
 * as the document {"exemplar_normals": "-", SECTION: {"camera": ...}}
 * (exemplar_normals only for exemplar_guide, which needs it) into *tmp. */
static int
read_camera(const char *flag, const char *section, const char *path,
	    lb_spec *tmp)
{
	unsigned char *text = NULL;
	size_t len = 0;
	json_t *cam, *doc;
	lb_error err;
	json_error_t jerr;
	int rc;

	lb_error_clear(&err);
	if (lb_file_read(path, LB_JOB_MAX_BYTES, &text, &len, &err) < 0) {
		lb_cli_err("--%s: %s", flag, err.msg);
		return LB_EXIT_USAGE;
	}
	cam = json_loadb((const char *)text, len, 0, &jerr);
	free(text);
	if (cam == NULL) {
		lb_cli_err("--%s: %s: not valid JSON: line %d: %s", flag, path,
			   jerr.line, jerr.text);
		return LB_EXIT_USAGE;
	}
	if (strcmp(section, "guide") == 0)
		doc = json_pack("{s:{s:o}}", section, "camera", cam);
	else
		doc = json_pack("{s:s,s:{s:o}}", "exemplar_normals", "-",
				section, "camera", cam);
	rc = doc != NULL ? lb_job_from_json(doc, tmp, 0, NULL, NULL, &err) : -1;
	json_decref(doc);
	if (rc < 0) {
		lb_cli_err("--%s: %s: %s", flag, path,
			   doc != NULL ? err.msg : "out of memory");
		return LB_EXIT_USAGE;
	}
	return LB_CLI_CONTINUE;
}

/* --camera FILE.json: exactly what guide.camera holds, checked by the job
 * parser. */
int
lb_cli_apply_camera(lb_spec *spec, const char *path)
{
	lb_spec tmp;
	int rc = read_camera("camera", "guide", path, &tmp);

	if (rc != LB_CLI_CONTINUE)
		return rc;
	free(spec->camera);
	spec->camera = tmp.camera;
	spec->n_camera = tmp.n_camera;
	tmp.camera = NULL;
	tmp.n_camera = 0;
	lb_spec_free(&tmp);
	return LB_CLI_CONTINUE;
}

/* --exemplar-camera FILE.json: exactly what exemplar_guide.camera holds
 * (one matrix). */
int
lb_cli_apply_exemplar_camera(lb_spec *spec, const char *path)
{
	lb_spec tmp;
	int rc = read_camera("exemplar-camera", "exemplar_guide", path, &tmp);

	if (rc != LB_CLI_CONTINUE)
		return rc;
	free(spec->ex_camera);
	spec->ex_camera = tmp.ex_camera;
	spec->n_ex_camera = tmp.n_ex_camera;
	tmp.ex_camera = NULL;
	tmp.n_ex_camera = 0;
	lb_spec_free(&tmp);
	return LB_CLI_CONTINUE;
}

/* "A:B" or "A" into two table entries (lighting.theta[0] / [1]). */
int
lb_cli_apply_angles(lb_spec *spec, const char *axis, const char *arg)
{
	char k0[32], k1[32], *colon, buf[128];
	double a, b;
	lb_error err;
	const lb_param_def *d0, *d1;

	snprintf(k0, sizeof k0, "lighting.%s[0]", axis);
	snprintf(k1, sizeof k1, "lighting.%s[1]", axis);
	d0 = lb_param_find(k0);
	d1 = lb_param_find(k1);
	if (d0 == NULL || d1 == NULL || strlen(arg) >= sizeof buf) {
		lb_cli_err("--%s: cannot set '%s'", axis, arg);
		return LB_EXIT_USAGE;
	}
	snprintf(buf, sizeof buf, "%s", arg);
	colon = strchr(buf, ':');
	if (colon != NULL)
		*colon = '\0';
	if (lb_cli_parse_number(buf, &a) < 0 ||
	    (colon != NULL && lb_cli_parse_number(colon + 1, &b) < 0)) {
		lb_cli_err("--%s: expected degrees A:B (first to last frame) or one angle A, not '%s'",
			   axis, arg);
		return LB_EXIT_USAGE;
	}
	if (colon == NULL)
		b = a;
	lb_error_clear(&err);
	if (lb_param_set(spec, d0, a, &err) < 0 ||
	    lb_param_set(spec, d1, b, &err) < 0) {
		lb_cli_err_report(&err);
		return LB_EXIT_USAGE;
	}
	/* explicit angles replace the job's keyframes */
	free(spec->keyframes);
	spec->keyframes = NULL;
	spec->n_keyframes = 0;
	return LB_CLI_CONTINUE;
}

/* --local X,Y,R,S[,DX,DY,DZ]: the numbers go through the job parser as one
 * edits.local entry, so the ranges and messages are the job document's. */
int
lb_cli_apply_local(lb_spec *spec, int *from_flags, const char *arg)
{
	static const char *const keys[] = { "x", "y", "radius", "strength" };
	double v[7];
	char buf[256], *s, *comma = NULL;
	int n = 0, rc = LB_CLI_CONTINUE;
	json_t *doc = NULL, *op = NULL, *dir = NULL;
	lb_spec tmp;
	lb_error err;
	lb_local_op *ops;

	if (strlen(arg) >= sizeof buf)
		goto bad;
	snprintf(buf, sizeof buf, "%s", arg);
	for (s = buf; n < 7; s = comma + 1) {
		comma = strchr(s, ',');
		if (comma != NULL)
			*comma = '\0';
		if (lb_cli_parse_number(s, &v[n]) < 0)
			goto bad;
		n++;
		if (comma == NULL)
			break;
	}
	if ((n != 4 && n != 7) || (comma != NULL && n == 7))
		goto bad;

	op = json_object();
	for (int i = 0; op != NULL && i < 4; i++)
		if (json_object_set_new(op, keys[i], json_real(v[i])) != 0)
			goto nomem;
	if (op != NULL && n == 7) {
		dir = json_pack("[fff]", v[4], v[5], v[6]);
		if (dir == NULL || json_object_set_new(op, "dir", dir) != 0)
			goto nomem;
	}
	doc = op ? json_pack("{s:{s:[O]}}", "edits", "local", op) : NULL;
	if (doc == NULL)
		goto nomem;
	lb_error_clear(&err);
	if (lb_job_from_json(doc, &tmp, 0, NULL, NULL, &err) < 0) {
		lb_cli_err("--local '%s': %s", arg, err.msg);
		rc = LB_EXIT_USAGE;
		goto out;
	}
	if (!*from_flags) {
		free(spec->local);
		spec->local = NULL;
		spec->n_local = 0;
		*from_flags = 1;
	}
	if (spec->n_local >= LB_MAX_LOCAL_OPS) {
		lb_cli_err("edits.local: at most %d local edits", LB_MAX_LOCAL_OPS);
		rc = LB_EXIT_USAGE;
	} else if ((ops = realloc(spec->local, ((size_t)spec->n_local + 1) *
					       sizeof *ops)) == NULL) {
		lb_cli_err("out of memory");
		rc = LB_EXIT_FAIL;
	} else {
		spec->local = ops;
		ops[spec->n_local++] = tmp.local[0];
	}
	lb_spec_free(&tmp);
	goto out;
bad:
	lb_cli_err("--local: expected X,Y,R,S or X,Y,R,S,DX,DY,DZ (numbers), not '%s'",
		   arg);
	return LB_EXIT_USAGE;
nomem:
	lb_cli_err("out of memory");
	rc = LB_EXIT_FAIL;
out:
	json_decref(op);
	json_decref(doc);
	return rc;
}

int
lb_cli_load_job(lb_spec *spec, const char *path)
{
	unsigned char *text = NULL;
	size_t len = 0;
	lb_error err;
	char *dir;
	int rc;

	lb_error_clear(&err);
	if (lb_file_read(path, LB_JOB_MAX_BYTES, &text, &len, &err) < 0) {
		lb_cli_err("%s", err.msg);
		return LB_EXIT_USAGE;
	}
	dir = lb_cli_dirname(path);
	if (dir == NULL) {
		free(text);
		lb_cli_err("out of memory");
		return LB_EXIT_FAIL;
	}
	rc = lb_job_parse((const char *)text, len, spec, 0, lb_cli_resolve_path,
			  dir, &err);
	free(dir);
	free(text);
	if (rc < 0) {
		lb_spec_init(spec);
		lb_cli_err("%s: %s", path, err.msg);
		return LB_EXIT_USAGE;
	}
	return LB_CLI_CONTINUE;
}
