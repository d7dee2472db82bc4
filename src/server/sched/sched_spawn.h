/* Child processes of the scheduler (sched_spawn.c). */
#ifndef LBD_SCHED_SPAWN_H
#define LBD_SCHED_SPAWN_H

#include <stddef.h>

/* Run argv[0] (searched in PATH when it has no '/') with stdin on
 * /dev/null, stderr (and stdout when with_stdout, else /dev/null) into
 * out (its first cap - 1 bytes, NUL-terminated), a clean signal state, no
 * other descriptor of the daemon, and LITBLIT_DIE_WITH=<our pid> in its
 * environment. While it runs, `stop` (when not NULL) is asked every
 * 100 ms; once it answers 1 the child is killed (SIGKILL). 0 with *res
 * once it has ended, or -1 when it could not be started or waited for
 * (out says why). */
typedef struct lbd_spawn_result {
	int status;	/* its exit status, when it exited */
	int signal;	/* the signal that ended it, else 0 */
	int stopped;	/* `stop` asked for it to be killed */
} lbd_spawn_result;
int lbd_spawn(char *const argv[], int with_stdout, char *out, size_t cap,
	      int (*stop)(void *ctx), void *ctx, lbd_spawn_result *res);

#endif
