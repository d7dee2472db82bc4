/* The job from its file, and the flags of render and preview that edit
 * the job's lists and compound values. Each function prints its own
 * message and returns LB_CLI_CONTINUE, or the exit status to end with. */
#ifndef LB_CLI_JOB_FLAGS_H
#define LB_CLI_JOB_FLAGS_H

#include "core/spec.h"

/* Read and parse the job file `path` into spec, its references relative
 * to the file's folder: LB_CLI_CONTINUE, or the exit status with the
 * error printed (spec then lb_spec_init'ed). */
int lb_cli_load_job(lb_spec *spec, const char *path);

/* -n / --position (`what`: "normals", "position"): the first flag
 * (*from_flags still 0, set here) replaces what the job file listed in
 * *list (*n_out entries), later ones add to it; a printf pattern adds the
 * files it names. */
int lb_cli_apply_refs(char ***list, int *n_out, int *from_flags,
		      const char *what, const char *arg);

/* --camera FILE.json: exactly what guide.camera holds, checked by the job
 * parser. */
int lb_cli_apply_camera(lb_spec *spec, const char *path);

/* --exemplar-camera FILE.json: exactly what exemplar_guide.camera holds
 * (one matrix), checked by the job parser. */
int lb_cli_apply_exemplar_camera(lb_spec *spec, const char *path);

/* --theta / --phi (`axis`) "A:B" or "A": lighting.AXIS[0] and [1]; they
 * replace the job's keyframes. */
int lb_cli_apply_angles(lb_spec *spec, const char *axis, const char *arg);

/* --local X,Y,R,S[,DX,DY,DZ]: one more edits.local entry; the first flag
 * (*from_flags still 0, set here) replaces the job file's. */
int lb_cli_apply_local(lb_spec *spec, int *from_flags, const char *arg);

#endif
