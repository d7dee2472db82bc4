/* litblitd's configuration: the built-in defaults, the config file
 * (libinih, key = value), then command-line flags over it. Every key has
 * one row in conf.c's table; etc/litblitd.conf documents each with its
 * default (tests/unit/test_conf.c keeps the two equal). */
#ifndef LBD_CONF_H
#define LBD_CONF_H

#include <limits.h>
#include <stddef.h>
#include <stdint.h>

#include "core/error.h"

typedef enum lbd_backend {
	LBD_BACKEND_LOCAL = 0,
	LBD_BACKEND_SLURM	/* one sbatch --array per job (sched_slurm.c) */
} lbd_backend;

typedef struct lbd_config {
	char listen_host[256];		/* "127.0.0.1", "::1", "0.0.0.0" */
	int listen_port;		/* 8080 */
	char state_dir[PATH_MAX];	/* /var/lib/litblit, ./litblit-state */
	int workers;			/* 0 = number of cores */
	char www_dir[PATH_MAX];		/* static files served at / */
	char log_file[PATH_MAX];	/* the log, reopened on SIGHUP; "" = stderr */
	size_t max_upload_bytes;	/* 64 MiB */
	/* uploads are checked (every chunk decoded) on a pool of their own:
	 * its threads, the checks that may wait beyond them, and each
	 * check's time limit in seconds */
	int verify_threads;		/* 2 */
	int verify_queue;		/* 8 */
	int verify_timeout_s;		/* 20 */
	uint64_t max_pixels;		/* 16777216 */
	int max_frames;			/* 2000 */
	int max_k;			/* 4096 */
	int max_queued_jobs;		/* 1000 */
	int max_job_cost;		/* 3000 (lbd_job_cost's unit); 0 = none */
	int max_client_frames;		/* 20000: frames one client may have
					 * queued or rendering; 0 = no cap */
	int max_client_running_jobs;	/* 0 = no cap besides the scheduler's */
	int frame_timeout_s;		/* 600: a frame's (a preparation's, an export's) wall-clock limit; 0 = none */
	uint64_t max_store_bytes;	/* 0 = no budget: the state dir's size */
	int max_previews;		/* 2: previews rendering at once */
	size_t preview_cache_bytes;	/* 256 MiB: prepared previews kept */
	int preview_timeout_s;		/* 10: a preview's wall-clock limit
					 * (preparing and rendering); 0 = none */
	int max_exports;		/* 1: animation encodes at once */
	/* the litblit CLI that encodes animations (and the Slurm nodes run
	 * when slurm_litblit is ""): $bindir/litblit, the build tree's when
	 * litblitd runs from one */
	char litblit_cli[PATH_MAX];
	int max_connections;		/* 4096 */
	int max_connections_per_client;	/* 256, per peer address; 0 = only
					 * the client_share of max_connections */
	int max_event_streams;		/* 1024: open SSE streams; 0 = no cap */
	/* the percentage of each global queue (max_queued_jobs, pending
	 * exports, max_event_streams, max_connections) one client may hold,
	 * so that others always find room: lbd_config_share */
	int client_share;		/* 50; 100 = no share */
	int request_timeout_s;		/* 60 */
	int stop_timeout_s;		/* 10: the most a stop takes */
	int job_ttl_s;			/* 7 days: finished jobs expire */
	int asset_ttl_s;		/* 1 day: assets no job uses expire */
	char tokens_file[PATH_MAX];	/* bearer tokens, one per line; "" = none */
	int allow_unauthenticated;	/* serve a non-loopback address without tokens */
	/* Host names served besides IP addresses and localhost (DNS
	 * rebinding), and the origins whose pages may use the API (CSRF,
	 * CORS): lists separated by spaces or commas, "" = none */
	char allowed_hosts[1024];	/* "" */
	char cors_origins[1024];	/* "" */
	int server_tokens;		/* 1: "Server: litblitd/VERSION", 0: no version */
	/* the URL clients reach the daemon at ("https://host[:port][/path]",
	 * no trailing slash): the status documents' URLs are absolute; ""
	 * = they are paths */
	char public_url[512];
	/* webhooks: the hosts a job's "webhook" may name (names or
	 * addresses, spaces or commas; "" = webhooks refused) and the
	 * signing secret ("whsec_" + base64, Standard Webhooks) */
	char webhook_hosts[1024];
	char webhook_secret[256];
	lbd_backend backend;		/* where frames render: "local", "slurm" */
	/* backend = slurm: the partition ("" = Slurm's default), frames per
	 * array task, the Slurm commands and the litblit CLI the nodes run
	 * ("" = litblit_cli) */
	char slurm_partition[128];	/* "" */
	int slurm_chunk;		/* 4 */
	char sbatch[PATH_MAX];		/* "sbatch" (searched in PATH) */
	char squeue[PATH_MAX];		/* "squeue" */
	char scancel[PATH_MAX];		/* "scancel" */
	char slurm_litblit[PATH_MAX];	/* "" */
} lbd_config;

/* Defaults, from the keys' table (conf.c), each parsed as a config-file
 * line would be; `installed` picks the state and www folders and the CLI
 * of an installed daemon (/var/lib/litblit or $STATE_DIRECTORY,
 * $pkgdatadir/www, $bindir/litblit) rather than the build tree's
 * (./litblit-state, $srcdir/www, $builddir/litblit). */
void lbd_config_defaults(lbd_config *c, int installed);

/* The folders a default may name ("@localstatedir@", ... in the table):
 * an installed daemon's, and the build tree's. */
typedef struct lbd_config_dirs {
	const char *localstatedir, *pkgdatadir, *bindir;
	const char *srcdir, *builddir;
} lbd_config_dirs;

/* The name of the table's i-th key (0, 1, ...); NULL past the last. */
const char *lbd_config_key_name(size_t i);

/* key's default as a config file writes it ("64M", "on", "" for none),
 * for a daemon installed (`installed`) or run from its build tree, with
 * the folders `dirs` (NULL: this build's), into buf (cap bytes). 0, or -1
 * with err: an unknown key, a default longer than cap - 1. The
 * environment ($STATE_DIRECTORY) is not looked at. */
int lbd_config_default_text(const char *key, int installed,
			    const lbd_config_dirs *dirs, char *buf, size_t cap,
			    lb_error *err);

/* c's limit on the job parameter `param` ("params.k", "frames"): the
 * value of the key the table links to it (max_k, max_frames); INT_MAX
 * when no key limits it. */
int lbd_config_param_max(const lbd_config *c, const char *param);

/* Read `path` (libinih) over `c`. Unknown keys and bad values are errors
 * naming the file, line and key. 0, or -1 with err. */
int lbd_config_load(lbd_config *c, const char *path, lb_error *err);

/* Set one key from its text form, as a config-file line would. 0, or -1
 * with err naming the key (its field) and starting "KEY: ". */
int lbd_config_set(lbd_config *c, const char *key, const char *value,
		   lb_error *err);

/* lbd_config_set for a key the user wrote as `shown` (a flag, "--listen"):
 * the message starts "SHOWN: ". */
int lbd_config_set_as(lbd_config *c, const char *key, const char *shown,
		      const char *value, lb_error *err);

/* Cross-key checks after flags: ports, limits, listening beyond loopback
 * without tokens unless allow_unauthenticated. 0, or -1 with err. */
int lbd_config_check(const lbd_config *c, lb_error *err);

/* What one client may hold of a global queue of `cap` places under
 * client_share: max(1, cap * client_share / 100), so below cap whenever
 * cap >= 2 and client_share < 100; cap itself at client_share = 100;
 * 0 (no cap) when cap <= 0. */
int lbd_config_share(const lbd_config *c, int cap);

/* 1 if host is a loopback address (127.0.0.0/8, ::1, localhost). */
int lbd_host_is_loopback(const char *host);

#endif
