/* litblitd's entry point: configuration, start-up of the store, the
 * scheduler and HTTP, the systemd readiness message, then waiting for a
 * signal (SIGHUP: reopen the log, reread the tokens) and shutting down in
 * order. */
#include <config.h>

#include <errno.h>
#include <inttypes.h>
#include <getopt.h>
#include <limits.h>
#include <pthread.h>
#include <signal.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <litblit/version.h>

#include "server/api/auth.h"
#include "server/conf.h"
#include "server/demo.h"
#include "server/log.h"
#include "server/api/api.h"
#include "server/sched/sched.h"
#include "server/store/store.h"
#include "server/store/store_idem.h"
#include "core/clock.h"
#include "core/heap.h"

#ifndef LBD_SYSCONFDIR
#define LBD_SYSCONFDIR "/etc"
#endif

#define EXIT_USAGE 2
#define EXIT_STATE_IN_USE 3	/* another litblitd holds the state dir */
#define EXPIRE_EVERY_S 60
#define FLUSH_EVERY_S 2		/* retry status writes that failed */
#define FD_RESERVE 64		/* listen socket, epoll, worker files, log */
/* Of stop_timeout: running frames get all but SCHED_STOP_LEFT_S of it to
 * finish (8 s of the default 10), and after all but HARD_STOP_LEFT_S
 * the process exits whatever is left (9.5 s of 10). */
#define SCHED_STOP_LEFT_S 2
#define HARD_STOP_LEFT_S 0.5

static void
usage(FILE *f)
{
	fputs("Usage: litblitd [-c FILE] [--listen ADDR:PORT] [--state-dir DIR]\n"
	      "                [--workers N] [--www DIR] [--demo]\n"
	      "The litblit render service: jobs, uploads and frames over HTTP.\n"
	      "\n"
	      "  -c, --config FILE    read FILE (default: " LBD_SYSCONFDIR
	      "/litblitd.conf when\n"
	      "                       installed, none in the build tree)\n"
	      "  -l, --listen ADDR:PORT  address to serve (127.0.0.1:8080; [::1]:8080)\n"
	      "  -s, --state-dir DIR  jobs, assets and frames live here\n"
	      "  -w, --workers N      render threads (0 = one per core)\n"
	      "      --www DIR        static files served at /\n"
	      "      --demo           submit the built-in sample job at start\n"
	      "  -h, --help           this text\n"
	      "  -V, --version        print the version\n"
	      "\n"
	      "Flags override the config file. See litblitd(8).\n",
	      f);
}

/* "litblitd 0.1.0", and the library's release when the liblitblit.so
 * loaded is another one's. */
static void
print_version(void)
{
	if (strcmp(lb_version(), PACKAGE_VERSION) == 0)
		printf("litblitd %s\n", PACKAGE_VERSION);
	else
		printf("litblitd %s (liblitblit %s)\n", PACKAGE_VERSION,
		       lb_version());
}

/* 1 when this executable runs from a configured build tree: configure
 * leaves config.status beside the programs it builds, and no installed
 * sbindir has one. (In the tree, ./litblitd is libtool's wrapper, which
 * runs .libs/litblitd: the folder above.) */
static int
in_build_tree(void)
{
	char exe[PATH_MAX], probe[PATH_MAX + 32];
	ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
	char *slash;

	if (n <= 0)
		return 0;
	exe[n] = '\0';
	slash = strrchr(exe, '/');
	if (slash == NULL)
		return 0;
	*slash = '\0';
	slash = strrchr(exe, '/');
	if (slash != NULL && strcmp(slash, "/.libs") == 0)
		*slash = '\0';
	if (snprintf(probe, sizeof probe, "%s/config.status", exe) >=
	    (int)sizeof probe)
		return 0;
	return access(probe, F_OK) == 0;
}

/* Every connection is a socket, and while it is sent a frame or a zip
 * entry also a file: max_connections needs twice as many descriptors plus
 * a reserve. The soft RLIMIT_NOFILE (often 1024) is raised as far as that,
 * within the hard limit, as redis does; when even the hard limit is lower,
 * fewer connections are served and the log says why. */
static void
fit_fd_limit(lbd_config *c)
{
	rlim_t want = (rlim_t)c->max_connections * 2 + FD_RESERVE;
	struct rlimit rl;
	int fit;

	if (getrlimit(RLIMIT_NOFILE, &rl) != 0 ||
	    rl.rlim_cur == RLIM_INFINITY || rl.rlim_cur >= want)
		return;
	{
		struct rlimit up = rl;

		up.rlim_cur = rl.rlim_max == RLIM_INFINITY || rl.rlim_max > want
			      ? want : rl.rlim_max;
		if (up.rlim_cur > rl.rlim_cur && setrlimit(RLIMIT_NOFILE, &up) == 0)
			rl = up;
	}
	if (rl.rlim_cur >= want)
		return;
	fit = rl.rlim_cur > FD_RESERVE + 2
	      ? (int)((rl.rlim_cur - FD_RESERVE) / 2) : 1;
	lbd_log("warning: max_connections %d lowered to %d: the open-files limit is %llu (hard %llu) and each connection may hold 2; raise it (LimitNOFILE= in the unit, ulimit -n)",
		c->max_connections, fit, (unsigned long long)rl.rlim_cur,
		(unsigned long long)rl.rlim_max);
	c->max_connections = fit;
}

/* systemd's readiness protocol (Type=notify): one datagram to the socket
 * in $NOTIFY_SOCKET, an abstract one when it starts with '@'. Without
 * the variable this does nothing. */
static void
sd_notify_msg(const char *msg)
{
	const char *path = getenv("NOTIFY_SOCKET");
	struct sockaddr_un sa;
	size_t n;
	socklen_t len;
	int fd;

	if (path == NULL || (path[0] != '/' && path[0] != '@'))
		return;
	n = strlen(path);
	if (n >= sizeof sa.sun_path)
		return;
	memset(&sa, 0, sizeof sa);
	sa.sun_family = AF_UNIX;
	memcpy(sa.sun_path, path, n);
	if (path[0] == '@')
		sa.sun_path[0] = '\0';
	len = (socklen_t)(offsetof(struct sockaddr_un, sun_path) + n +
			  (path[0] == '@' ? 0 : 1));
	fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	if (fd < 0)
		return;
	if (sendto(fd, msg, strlen(msg), MSG_NOSIGNAL, (struct sockaddr *)&sa,
		   len) < 0)
		lbd_log("warning: cannot notify systemd (%s): %s", path,
			LB_STRERROR(errno));
	close(fd);
}

/* SIGTERM, SIGINT and SIGHUP are blocked in every thread and taken by
 * sigtimedwait (serve, watchdog). This handler is the backstop for one
 * that reaches a thread anyway: under valgrind a SIGTERM reached a worker
 * in fsync that way, and the default action ended the daemon mid-write
 * instead of stopping it. The handler only records the signal, which the
 * waits below take within a second or two (sa_flags SA_RESTART: the
 * interrupted call goes on). */
static volatile sig_atomic_t caught;

static void
catch_signal(int sig)
{
	__atomic_store_n(&caught, sig, __ATOMIC_RELEASE);
}

/* The signal the handler recorded (and forget it), or 0. */
static int
take_caught(void)
{
	return __atomic_exchange_n(&caught, 0, __ATOMIC_ACQ_REL);
}

static void
install_backstop(void)
{
	static const int sigs[] = { SIGTERM, SIGINT, SIGHUP };
	struct sigaction sa;

	memset(&sa, 0, sizeof sa);
	sa.sa_handler = catch_signal;
	sigemptyset(&sa.sa_mask);
	sa.sa_flags = SA_RESTART;
	for (size_t i = 0; i < sizeof sigs / sizeof sigs[0]; i++)
		(void)sigaction(sigs[i], &sa, NULL);
}

/* After the stop signal: a second one, or shutdown taking longer than
 * stop_timeout less HARD_STOP_LEFT_S, ends the process at once. The
 * state on disk is consistent at any moment (atomic writes); a restart
 * resumes what was cut short. */
static int shutdown_done;	/* set (atomically) once main is finished */
static double hard_stop_s = 9.5;	/* set before the stop signal */

static void *
watchdog(void *arg)
{
	const sigset_t *set = arg;
	struct timespec now, end, left;
	int sig;

	clock_gettime(CLOCK_MONOTONIC, &end);
	end.tv_sec += (time_t)hard_stop_s;
	end.tv_nsec += (long)((hard_stop_s - (double)(time_t)hard_stop_s) * 1e9);
	if (end.tv_nsec >= 1000000000L) {
		end.tv_sec++;
		end.tv_nsec -= 1000000000L;
	}
	for (;;) {
		clock_gettime(CLOCK_MONOTONIC, &now);
		left.tv_sec = end.tv_sec - now.tv_sec;
		left.tv_nsec = end.tv_nsec - now.tv_nsec;
		if (left.tv_nsec < 0) {
			left.tv_sec--;
			left.tv_nsec += 1000000000L;
		}
		if (left.tv_sec < 0) {
			sig = 0;
			break;
		}
		if (left.tv_sec >= 1) {	/* a second at most: the backstop */
			left.tv_sec = 1;
			left.tv_nsec = 0;
		}
		sig = sigtimedwait(set, NULL, &left);
		if (sig > 0)
			break;
		if ((sig = take_caught()) > 0)
			break;
		if (errno != EINTR && errno != EAGAIN)
			break;
	}
	if (__atomic_load_n(&shutdown_done, __ATOMIC_ACQUIRE))
		return NULL;
	if (sig > 0)
		lbd_log("second signal (%s): exiting now", strsignal(sig));
	else
		lbd_log("shutdown took longer than %.1f s (stop_timeout less %.1f s): exiting now",
			hard_stop_s, HARD_STOP_LEFT_S);
	_exit(1);
	return NULL;
}

/* The configuration: the defaults, the config file (given, or the
 * installed one), then the flags over it; *demo set by --demo. -1 to go
 * on, else the exit status (help, version, a usage or config error). */
static int
configure(int argc, char **argv, lbd_config *cfg, int *demo)
{
	static const struct option opts[] = {
		{ "config", required_argument, NULL, 'c' },
		{ "listen", required_argument, NULL, 'l' },
		{ "state-dir", required_argument, NULL, 's' },
		{ "workers", required_argument, NULL, 'w' },
		{ "www", required_argument, NULL, 'W' },
		{ "help", no_argument, NULL, 'h' },
		{ "version", no_argument, NULL, 'V' },
		{ "demo", no_argument, NULL, 'D' },
		{ NULL, 0, NULL, 0 }
	};
	const char *config = NULL;
	const char *flag_key[32], *flag_name[32], *flag_val[32];
	int nflags = 0, installed, opt, i;
	struct stat st;
	lb_error err;

	while ((opt = getopt_long(argc, argv, "c:l:s:w:hV", opts, NULL)) != -1) {
		const char *key = NULL, *name = NULL;

		switch (opt) {
		case 'c': config = optarg; break;
		case 'l': key = "listen", name = "--listen"; break;
		case 's': key = "state_dir", name = "--state-dir"; break;
		case 'w': key = "workers", name = "--workers"; break;
		case 'W': key = "www_dir", name = "--www"; break;
		case 'h': usage(stdout); return 0;
		case 'V': print_version(); return 0;
		case 'D': *demo = 1; break;
		default: usage(stderr); return EXIT_USAGE;
		}
		if (key != NULL) {
			if (nflags == 32) {
				fputs("litblitd: too many flags\n", stderr);
				return EXIT_USAGE;
			}
			flag_key[nflags] = key;
			flag_name[nflags] = name;
			flag_val[nflags++] = optarg;
		}
	}
	if (optind < argc) {
		fprintf(stderr, "litblitd: unexpected argument '%s'\n"
			"Try 'litblitd --help'.\n", argv[optind]);
		return EXIT_USAGE;
	}
	installed = !in_build_tree();
	lbd_config_defaults(cfg, installed);
	lb_error_clear(&err);
	if (config == NULL && installed &&
	    stat(LBD_SYSCONFDIR "/litblitd.conf", &st) == 0)
		config = LBD_SYSCONFDIR "/litblitd.conf";
	if (config != NULL && lbd_config_load(cfg, config, &err) < 0) {
		fprintf(stderr, "litblitd: %s\n", err.msg);
		return EXIT_USAGE;
	}
	for (i = 0; i < nflags; i++)
		if (lbd_config_set_as(cfg, flag_key[i], flag_name[i],
				      flag_val[i], &err) < 0) {
			fprintf(stderr, "litblitd: %s\n", err.msg);
			return EXIT_USAGE;
		}
	if (lbd_config_check(cfg, &err) < 0) {
		fprintf(stderr, "litblitd: %s\n", err.msg);
		return EXIT_USAGE;
	}
	return -1;
}

/* Open the tokens, the state dir and the scheduler, and listen. -1 when
 * all is up, else the exit status (logged; srv closed). */
static int
open_server(lbd_server *srv, double t0)
{
	lb_error err;
	lbd_stats stats;
	int busy = 0;

	lb_error_clear(&err);
	srv->started_at = t0;
	if (srv->cfg.tokens_file[0] != '\0' &&
	    lbd_auth_load(srv->cfg.tokens_file, &srv->tokens, &srv->admins,
			  &err) < 0) {
		lbd_log("%s", err.msg);
		return EXIT_USAGE;
	}
	fit_fd_limit(&srv->cfg);
	/* the state dir's lock before anything in it changes: a second
	 * daemon must not sweep, recover or render the first one's jobs */
	srv->store = lbd_store_open_locked(srv->cfg.state_dir, &busy, &err);
	if (srv->store == NULL) {
		lbd_log(busy ? "%s" : "state dir: %s", err.msg);
		lbd_server_close(srv, srv->cfg.stop_timeout_s - SCHED_STOP_LEFT_S);
		return busy ? EXIT_STATE_IN_USE : 1;
	}
	/* a kill -9 mid-write leaves temporary files; with the Slurm backend
	 * the nodes may be writing frames right now, so only old ones go */
	{
		int n = lbd_store_sweep_job_temps(srv->store,
			srv->cfg.backend == LBD_BACKEND_LOCAL ? 0 : 3600);

		if (n > 0)
			lbd_log("removed %d temporary file%s left in job folders by an earlier run",
				n, n == 1 ? "" : "s");
	}
	/* the idempotency keys of the last 24 hours' submissions */
	lb_error_clear(&err);
	srv->idem = lbd_idem_open(srv->cfg.state_dir, lb_clock_real(), &err);
	if (srv->idem == NULL) {
		lbd_log("state dir: idempotency keys: %s", err.msg);
		lbd_server_close(srv, srv->cfg.stop_timeout_s - SCHED_STOP_LEFT_S);
		return 1;
	}
	if (err.code != LB_OK)
		lbd_log("state dir: idempotency keys: %s", err.msg);
	if (lbd_store_set_budget(srv->store, srv->cfg.max_store_bytes, &err) < 0) {
		lbd_log("state dir: %s", err.msg);
		lbd_server_close(srv, srv->cfg.stop_timeout_s - SCHED_STOP_LEFT_S);
		return 1;
	}
	if (srv->cfg.max_store_bytes > 0)
		lbd_log("state dir: %" PRIu64 " of max_store_bytes %" PRIu64 " in use",
			lbd_store_used(srv->store), srv->cfg.max_store_bytes);
	srv->sched = lbd_sched_new(srv->store, &srv->cfg, &err);
	if (srv->sched == NULL) {
		lbd_log("scheduler: %s", err.msg);
		lbd_server_close(srv, srv->cfg.stop_timeout_s - SCHED_STOP_LEFT_S);
		return 1;
	}
	/* the webhooks' deliveries, on a thread of their own */
	if (lbd_hooks_start(srv, lbd_api_job_status, &err) < 0) {
		lbd_log("webhooks: %s", err.msg);
		lbd_server_close(srv, srv->cfg.stop_timeout_s - SCHED_STOP_LEFT_S);
		return err.code == LB_EINVAL ? EXIT_USAGE : 1;
	}
	if (lbd_server_listen(srv, &err) < 0) {
		lbd_log("%s", err.msg);
		lbd_server_close(srv, srv->cfg.stop_timeout_s - SCHED_STOP_LEFT_S);
		return 1;
	}
	lbd_sched_stats(srv->sched, &stats);
	{
		int v6 = strchr(srv->cfg.listen_host, ':') != NULL;

		lbd_log("listening on http://%s%s%s:%d/ (state %s, %d workers%s, %.0f ms)",
			v6 ? "[" : "", srv->cfg.listen_host, v6 ? "]" : "",
			lbd_server_port(srv), lbd_store_dir(srv->store),
			stats.workers,
			lbd_auth_on(srv) ? ", bearer tokens required" : "",
			(lb_clock_real() - t0) * 1e3);
	}
	if (!lbd_auth_on(srv) && !lbd_host_is_loopback(srv->cfg.listen_host))
		lbd_log("warning: serving %s without authentication (allow_unauthenticated = true)",
			srv->cfg.listen_host);
	return -1;
}

/* The demo job's link: the form with the job open (/?job=ID). A wildcard
 * listen address is shown as loopback, which a browser here can open. */
static void
submit_demo(lbd_server *srv)
{
	char id[LBD_JOB_ID_LEN + 1];
	const char *host = srv->cfg.listen_host;
	int v6;
	lb_error err;

	if (strcmp(host, "0.0.0.0") == 0 || host[0] == '\0')
		host = "127.0.0.1";
	else if (strcmp(host, "::") == 0)
		host = "::1";
	v6 = strchr(host, ':') != NULL;
	lb_error_clear(&err);
	if (lbd_demo_submit(srv->store, srv->sched, id, &err) < 0) {
		lbd_log("demo job: %s", err.msg);
		return;
	}
	lbd_log("demo job %s submitted", id);
	/* on stdout as well, alone on its line, whatever log_file says */
	printf("litblitd: the demo job: open http://%s%s%s:%d/?job=%s\n",
	       v6 ? "[" : "", host, v6 ? "]" : "", lbd_server_port(srv), id);
	fflush(stdout);
}

/* SIGHUP: log_file opened again first (logrotate has renamed it: the
 * lines below go to the new file), then tokens_file read again. What
 * fails keeps what was in use and says why; nothing else of the
 * configuration is read again. */
static void
reload(lbd_server *srv)
{
	lb_error err;
	int nt, na;

	lb_error_clear(&err);
	if (srv->cfg.log_file[0] != '\0') {
		if (lbd_log_file(srv->cfg.log_file, &err) < 0)
			lbd_log("SIGHUP: %s: the log stays in the file open before",
				err.msg);
		else
			lbd_log("SIGHUP: log_file %s reopened", srv->cfg.log_file);
	}
	lb_error_clear(&err);
	if (srv->cfg.tokens_file[0] == '\0') {
		lbd_log("SIGHUP: no tokens_file is set: authentication stays off (set tokens_file and restart litblitd to turn it on)");
		return;
	}
	if (lbd_auth_reload(srv, &nt, &na, &err) < 0)
		lbd_log("SIGHUP: %s: the tokens read before stay in use", err.msg);
	else if (nt == 0)
		lbd_log("SIGHUP: tokens_file %s reloaded: it has no token, so every request that needs one is refused (401) until a token is added and litblitd gets SIGHUP again",
			srv->cfg.tokens_file);
	else
		lbd_log("SIGHUP: tokens_file %s reloaded: %d token%s (%d admin%s)",
			srv->cfg.tokens_file, nt, nt == 1 ? "" : "s", na,
			na == 1 ? "" : "s");
}

/* Serve until SIGTERM or SIGINT (returned), flushing unsaved status files
 * every FLUSH_EVERY_S and expiring old jobs every EXPIRE_EVERY_S. */
static int
serve(lbd_server *srv, const sigset_t *set)
{
	struct timespec every = { FLUSH_EVERY_S, 0 };
	double last_expire = lb_clock_mono();
	int sig;

	for (;;) {
		sig = sigtimedwait(set, NULL, &every);
		if (sig < 0 && (errno == EAGAIN || errno == EINTR)) {
			int c = take_caught();

			sig = c > 0 ? c : sig;
		}
		if (sig == SIGTERM || sig == SIGINT)
			return sig;
		if (sig == SIGHUP) {
			reload(srv);
			continue;
		}
		if (sig < 0 && errno != EAGAIN && errno != EINTR) {
			lbd_log("sigtimedwait: %s", LB_STRERROR(errno));
			return SIGTERM;
		}
		if (sig < 0 && errno == EAGAIN) {
			int n;

			(void)lbd_sched_flush(srv->sched);
			if (lb_clock_mono() - last_expire < EXPIRE_EVERY_S)
				continue;
			last_expire = lb_clock_mono();
			n = lbd_sched_expire(srv->sched);
			if (n > 0)
				lbd_log("expired %d finished job%s older than %d s",
					n, n == 1 ? "" : "s", srv->cfg.job_ttl_s);
		}
	}
}

int
main(int argc, char **argv)
{
	static lbd_server srv;	/* large (counters, paths): not on the stack */
	int demo = 0, rc, sig;
	sigset_t set;
	pthread_t wd;
	double t0;

	lb_heap_tune();
	t0 = lb_clock_real();
	if ((rc = configure(argc, argv, &srv.cfg, &demo)) >= 0)
		return rc;
	if (srv.cfg.log_file[0] != '\0') {
		lb_error err;

		lb_error_clear(&err);
		/* before any thread logs: a configuration error, as others */
		if (lbd_log_file(srv.cfg.log_file, &err) < 0) {
			fprintf(stderr, "litblitd: %s\n", err.msg);
			return EXIT_USAGE;
		}
	}
	/* threads inherit the mask: only sigtimedwait sees these */
	sigemptyset(&set);
	sigaddset(&set, SIGTERM);
	sigaddset(&set, SIGINT);
	sigaddset(&set, SIGHUP);
	pthread_sigmask(SIG_BLOCK, &set, NULL);
	install_backstop();
	signal(SIGPIPE, SIG_IGN);
	if ((rc = open_server(&srv, t0)) >= 0)
		return rc;
	if (demo)
		submit_demo(&srv);
	sd_notify_msg("READY=1");
	sig = serve(&srv, &set);

	t0 = lb_clock_real();
	lbd_log("%s: stopping", sig == SIGINT ? "SIGINT" : "SIGTERM");
	sd_notify_msg("STOPPING=1");
	hard_stop_s = srv.cfg.stop_timeout_s - HARD_STOP_LEFT_S;
	if (pthread_create(&wd, NULL, watchdog, &set) == 0)
		pthread_detach(wd);
	lbd_server_close(&srv, srv.cfg.stop_timeout_s - SCHED_STOP_LEFT_S);
	lbd_log("stopped in %.0f ms", (lb_clock_real() - t0) * 1e3);
	__atomic_store_n(&shutdown_done, 1, __ATOMIC_RELEASE);
	return 0;
}
