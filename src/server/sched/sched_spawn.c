/* Child processes of the scheduler: the Slurm commands and the litblit
 * CLI that encodes animations. posix_spawn, never fork in a threaded
 * daemon; the child gets a clean signal state (the daemon blocks SIGTERM,
 * SIGINT and SIGHUP in every thread for sigtimedwait, and ignores
 * SIGPIPE) and none of the daemon's descriptors but the three it is
 * given, and LITBLIT_DIE_WITH=<the daemon's pid> in its environment, by
 * which the litblit CLI dies with the daemon even when the daemon is
 * killed with SIGKILL (outside systemd, nothing else would end it). */
#define _GNU_SOURCE 1	/* posix_spawn_file_actions_addclosefrom_np */

#include "server/sched/sched_spawn.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "core/error.h"
#include <signal.h>
#include <spawn.h>
#include <stdint.h>
#include <stdlib.h>
#include <sys/wait.h>

extern char **environ;

/* How often a running child's `stop` is asked. */
#define POLL_MS 100

static void
keep(char *out, size_t cap, size_t *got, const char *buf, size_t r)
{
	size_t n;

	if (cap == 0 || *got + 1 >= cap)
		return;
	n = r < cap - 1 - *got ? r : cap - 1 - *got;
	memcpy(out + *got, buf, n);
	*got += n;
	out[*got] = '\0';
}

/* The daemon's environment for a child, without any LITBLIT_DIE_WITH of
 * its own and with `die_with` ("LITBLIT_DIE_WITH=<our pid>") when it is
 * not empty: the litblit CLI then dies with the daemon, even of a
 * SIGKILL (encode.c). The array is malloc'd, its strings are not. */
static char **
child_env(const char *die_with)
{
	size_t n = 0, k = 0;
	char **e;

	while (environ[n] != NULL)
		n++;
	if (n > SIZE_MAX / sizeof *e - 2 ||
	    (e = malloc((n + 2) * sizeof *e)) == NULL)
		return NULL;
	for (size_t i = 0; i < n; i++)
		if (strncmp(environ[i], "LITBLIT_DIE_WITH=", 17) != 0)
			e[k++] = environ[i];
	if (die_with[0] != '\0')
		e[k++] = (char *)die_with;
	e[k] = NULL;
	return e;
}

int
lbd_spawn(char *const argv[], int with_stdout, char *out, size_t cap,
	  int (*stop)(void *ctx), void *ctx, lbd_spawn_result *res)
{
	char die_with[48], **envp;
	posix_spawn_file_actions_t fa;
	posix_spawnattr_t attr;
	sigset_t none, dflt;
	int fds[2], st = 0, rc, killed = 0;
	size_t got = 0;
	pid_t pid;

	memset(res, 0, sizeof *res);
	if (cap > 0)
		out[0] = '\0';
	if (snprintf(die_with, sizeof die_with, "LITBLIT_DIE_WITH=%ld",
		     (long)getpid()) >= (int)sizeof die_with)
		die_with[0] = '\0';
	if (pipe2(fds, O_CLOEXEC) < 0) {
		snprintf(out, cap, "cannot run %s: %s", argv[0],
			 LB_STRERROR(errno));
		return -1;
	}
	posix_spawn_file_actions_init(&fa);
	posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
	if (with_stdout)
		posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
	else
		posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
	posix_spawn_file_actions_adddup2(&fa, fds[1], 2);
	posix_spawn_file_actions_addclosefrom_np(&fa, 3);
	posix_spawnattr_init(&attr);
	sigemptyset(&none);
	sigemptyset(&dflt);
	sigaddset(&dflt, SIGPIPE);
	sigaddset(&dflt, SIGTERM);
	sigaddset(&dflt, SIGINT);
	sigaddset(&dflt, SIGHUP);
	posix_spawnattr_setsigmask(&attr, &none);
	posix_spawnattr_setsigdefault(&attr, &dflt);
	posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK |
					POSIX_SPAWN_SETSIGDEF);
	envp = child_env(die_with);
	rc = envp == NULL ? ENOMEM : strchr(argv[0], '/') != NULL ?
	     posix_spawn(&pid, argv[0], &fa, &attr, argv, envp) :
	     posix_spawnp(&pid, argv[0], &fa, &attr, argv, envp);
	posix_spawn_file_actions_destroy(&fa);
	posix_spawnattr_destroy(&attr);
	free(envp);
	close(fds[1]);
	if (rc != 0) {
		close(fds[0]);
		snprintf(out, cap, "cannot run %s: %s", argv[0], LB_STRERROR(rc));
		return -1;
	}
	for (;;) {
		struct pollfd p = { fds[0], POLLIN, 0 };
		char buf[512];
		ssize_t r;
		int n = poll(&p, 1, stop != NULL ? POLL_MS : -1);

		if (n < 0 && errno != EINTR)
			break;
		if (!killed && stop != NULL && stop(ctx)) {
			kill(pid, SIGKILL);
			killed = 1;
		}
		if (n <= 0)
			continue;
		r = read(fds[0], buf, sizeof buf);
		if (r < 0 && errno == EINTR)
			continue;
		if (r <= 0)
			break;	/* EOF: every writer (the child) is gone */
		keep(out, cap, &got, buf, (size_t)r);
	}
	close(fds[0]);
	while (waitpid(pid, &st, 0) < 0)
		if (errno != EINTR) {
			snprintf(out, cap, "%s: lost its exit status: %s",
				 argv[0], LB_STRERROR(errno));
			return -1;
		}
	res->stopped = killed;
	if (WIFEXITED(st)) {
		res->status = WEXITSTATUS(st);
		return 0;
	}
	res->signal = WIFSIGNALED(st) ? WTERMSIG(st) : -1;
	return 0;
}
