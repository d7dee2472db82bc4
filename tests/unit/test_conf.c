/* litblitd's configuration (src/server/conf.c): the defaults a daemon
 * starts with, a config file's values, each error message a user sees
 * for a bad file, key or value, the job parameters the keys limit, and
 * etc/litblitd.conf against the keys' table (every key listed, with the
 * table's default). */
#include "testutil.h"

#include <errno.h>

#include "server/conf.h"

/* The folders etc/litblitd.conf's defaults name: a --prefix=/usr
 * --localstatedir=/var install (the systemd unit's too). */
static const lbd_config_dirs usr_dirs = {
	"/var", "/usr/share/litblit", "/usr/bin", "/src", "/build"
};

/* A scratch file holding `text`; the path is in `path` (PATH_MAX). */
static void
write_file(char *path, const char *text)
{
	FILE *f;
	int fd;

	snprintf(path, PATH_MAX, "/tmp/test_conf.XXXXXX");
	fd = mkstemp(path);
	assert_true(fd >= 0);
	f = fdopen(fd, "w");
	assert_non_null(f);
	assert_int_equal(fputs(text, f) >= 0, 1);
	assert_int_equal(fclose(f), 0);
}

/* Load `text` as a config file over the build tree's defaults: the rc,
 * with the message (the path replaced by "FILE") in msg. */
static int
load_text(lbd_config *c, const char *text, char *msg, size_t cap)
{
	char path[PATH_MAX];
	lb_error err;
	int rc;

	lbd_config_defaults(c, 0);
	write_file(path, text);
	lb_error_clear(&err);
	rc = lbd_config_load(c, path, &err);
	if (strncmp(err.msg, path, strlen(path)) == 0)
		snprintf(msg, cap, "FILE%s", err.msg + strlen(path));
	else
		snprintf(msg, cap, "%s", err.msg);
	unlink(path);
	return rc;
}

/* The defaults a user sees when litblitd runs without a config file. */
static void
test_defaults(void **state)
{
	lbd_config c;

	(void)state;
	lbd_config_defaults(&c, 0);
	assert_string_equal(c.listen_host, "127.0.0.1");
	assert_int_equal(c.listen_port, 8080);
	assert_string_equal(c.state_dir, "./litblit-state");
	assert_int_equal(c.workers, 0);
	assert_string_equal(c.log_file, "");	/* stderr, as before the key */
	assert_true(c.max_upload_bytes == (size_t)64 << 20);
	assert_int_equal(c.verify_threads, 2);
	assert_int_equal(c.verify_queue, 8);
	assert_int_equal(c.verify_timeout_s, 20);
	assert_true(c.max_pixels == 16777216);
	assert_int_equal(c.max_frames, 2000);
	assert_int_equal(c.max_k, 4096);
	assert_int_equal(c.max_queued_jobs, 1000);
	assert_int_equal(c.max_job_cost, 3000);
	assert_int_equal(c.max_client_frames, 20000);
	assert_int_equal(c.max_client_running_jobs, 0);
	assert_int_equal(c.frame_timeout_s, 600);
	assert_true(c.max_store_bytes == 0);
	assert_int_equal(c.max_previews, 2);
	assert_true(c.preview_cache_bytes == (size_t)256 << 20);
	assert_int_equal(c.preview_timeout_s, 10);
	assert_int_equal(c.max_exports, 1);
	assert_int_equal(c.max_connections, 4096);
	assert_int_equal(c.max_connections_per_client, 256);
	assert_int_equal(c.max_event_streams, 1024);
	assert_int_equal(c.client_share, 50);
	assert_int_equal(c.request_timeout_s, 60);
	assert_int_equal(c.stop_timeout_s, 10);
	assert_int_equal(c.job_ttl_s, 7 * 24 * 3600);
	assert_int_equal(c.asset_ttl_s, 24 * 3600);
	assert_string_equal(c.tokens_file, "");
	assert_int_equal(c.allow_unauthenticated, 0);
	assert_string_equal(c.allowed_hosts, "");
	assert_string_equal(c.cors_origins, "");
	assert_int_equal(c.server_tokens, 1);
	assert_int_equal(c.backend, LBD_BACKEND_LOCAL);
	assert_string_equal(c.slurm_partition, "");
	assert_int_equal(c.slurm_chunk, 4);
	assert_string_equal(c.sbatch, "sbatch");
	assert_string_equal(c.squeue, "squeue");
	assert_string_equal(c.scancel, "scancel");
	assert_string_equal(c.slurm_litblit, "");
	/* the build tree's folders */
	assert_string_equal(c.www_dir, LBD_SRCDIR "/www");
	assert_string_equal(c.litblit_cli, LBD_BUILDDIR "/litblit");
	assert_int_equal(lbd_config_check(&c, NULL), 0);
}

/* An installed daemon's folders, and systemd's StateDirectory= (the first
 * of a colon-separated list) over the state folder. */
static void
test_defaults_installed(void **state)
{
	lbd_config c;

	(void)state;
	unsetenv("STATE_DIRECTORY");
	lbd_config_defaults(&c, 1);
	assert_string_equal(c.state_dir, LBD_LOCALSTATEDIR "/lib/litblit");
	assert_string_equal(c.www_dir, LBD_PKGDATADIR "/www");
	assert_string_equal(c.litblit_cli, LBD_BINDIR "/litblit");
	assert_int_equal(c.max_k, 4096);
	setenv("STATE_DIRECTORY", "/srv/litblit:/srv/other", 1);
	lbd_config_defaults(&c, 1);
	assert_string_equal(c.state_dir, "/srv/litblit");
	unsetenv("STATE_DIRECTORY");
}

/* Every key's default text parses (as a file line would) and names no
 * unknown folder. */
static void
test_default_texts(void **state)
{
	char v[PATH_MAX + 64], small[4];
	lbd_config c;
	lb_error err;
	const char *key;
	size_t i;

	(void)state;
	lbd_config_defaults(&c, 0);
	for (i = 0; (key = lbd_config_key_name(i)) != NULL; i++) {
		for (int installed = 0; installed < 2; installed++) {
			assert_int_equal(lbd_config_default_text(key, installed,
								 &usr_dirs, v,
								 sizeof v, &err), 0);
			if (strchr(v, '@') != NULL)
				fail_msg("%s: default '%s' names an unknown folder",
					 key, v);
			if (lbd_config_set(&c, key, v, &err) != 0)
				fail_msg("%s: the default '%s' does not parse: %s",
					 key, v, err.msg);
		}
	}
	assert_true(i >= 41);
	assert_int_equal(lbd_config_default_text("www_dir", 1, &usr_dirs, v,
						 sizeof v, NULL), 0);
	assert_string_equal(v, "/usr/share/litblit/www");
	assert_int_equal(lbd_config_default_text("www_dir", 0, &usr_dirs, v,
						 sizeof v, NULL), 0);
	assert_string_equal(v, "/src/www");
	assert_int_equal(lbd_config_default_text("max_upload_bytes", 0, NULL,
						 v, sizeof v, NULL), 0);
	assert_string_equal(v, "64M");
	assert_int_equal(lbd_config_default_text("nope", 0, NULL, v, sizeof v,
						 &err), -1);
	assert_string_equal(err.msg, "unknown key 'nope'");
	assert_int_equal(lbd_config_default_text("state_dir", 1, &usr_dirs,
						 small, sizeof small, &err), -1);
	assert_string_equal(err.msg,
			    "state_dir: the default (@localstatedir@/lib/litblit) is longer than 3 bytes");
}

/* A file's values, over the defaults; the others stay. */
static void
test_load(void **state)
{
	char msg[LB_ERROR_MSG_MAX];
	lbd_config c;

	(void)state;
	assert_int_equal(load_text(&c,
				   "# a comment\n"
				   "; another\n"
				   "listen = [::1]:9090\n"
				   "workers = 3\n"
				   "max_upload_bytes = 2MiB\n"
				   "max_pixels = 1K\n"
				   "max_k = 64\n"
				   "server_tokens = off\n"
				   "allow_unauthenticated = yes\n"
				   "backend = slurm\n"
				   "slurm_partition = gpu,cpu\n"
				   "allowed_hosts = a.example b.example\n"
				   "tokens_file =\n"
				   "log_file = /var/log/litblitd.log\n",
				   msg, sizeof msg), 0);
	assert_string_equal(c.listen_host, "::1");
	assert_int_equal(c.listen_port, 9090);
	assert_int_equal(c.workers, 3);
	assert_true(c.max_upload_bytes == 2u << 20);
	assert_true(c.max_pixels == 1024);
	assert_int_equal(c.max_k, 64);
	assert_int_equal(c.server_tokens, 0);
	assert_int_equal(c.allow_unauthenticated, 1);
	assert_int_equal(c.backend, LBD_BACKEND_SLURM);
	assert_string_equal(c.slurm_partition, "gpu,cpu");
	assert_string_equal(c.allowed_hosts, "a.example b.example");
	assert_string_equal(c.tokens_file, "");
	assert_string_equal(c.log_file, "/var/log/litblitd.log");
	assert_int_equal(c.max_frames, 2000);	/* not in the file */
	assert_string_equal(c.sbatch, "sbatch");
}

/* Each message a user sees for a bad line, with the file and line. */
static void
test_load_errors(void **state)
{
	static const struct {
		const char *text, *msg;
	} cases[] = {
		{ "workers = 2\nmax_kk = 3\n",
		  "FILE:2: unknown key 'max_kk'" },
		{ "workers = two\n",
		  "FILE:1: workers: 'two' is not an integer" },
		{ "workers = -1\n",
		  "FILE:1: workers: '-1' is not an integer" },
		{ "workers = 1025\n",
		  "FILE:1: workers: must be in 0..1024, not '1025'" },
		{ "max_upload_bytes = 12Q\n",
		  "FILE:1: max_upload_bytes: '12Q' is not a size (an integer, optionally with K, M or G)" },
		{ "max_upload_bytes = 1000\n",
		  "FILE:1: max_upload_bytes: must be in 1024..1099511627776, not '1000'" },
		{ "max_k = 5000\n",
		  "FILE:1: max_k: must be in 1..4096, not '5000'" },
		{ "max_frames = 10000\n",
		  "FILE:1: max_frames: must be in 1..9999, not '10000'" },
		{ "stop_timeout = 1\n",
		  "FILE:1: stop_timeout: must be in 2..86400, not '1'" },
		{ "server_tokens = maybe\n",
		  "FILE:1: server_tokens: 'maybe' is not a boolean (true or false)" },
		{ "backend = pbs\n",
		  "FILE:1: backend: 'pbs' is not one of local (its own worker threads) and slurm (sbatch --array)" },
		{ "listen = 8080\n",
		  "FILE:1: listen: '8080' is not ADDR:PORT (e.g. 127.0.0.1:8080 or [::1]:8080)" },
		{ "listen = example.org:80\n",
		  "FILE:1: listen: 'example.org' is not a numeric IPv4 or IPv6 address (or localhost)" },
		{ "listen = 127.0.0.1:70000\n",
		  "FILE:1: listen: '70000' is not a port number in 0..65535" },
		{ "state_dir =\n",
		  "FILE:1: state_dir: must not be empty" },
		{ "slurm_partition = a b\n",
		  "FILE:1: slurm_partition: 'a b' is not a partition name" },
		{ "workers = 1\nworkers = 2\n",
		  "FILE:2: workers: set more than once" },
		{ "[daemon]\nworkers = 1\n",
		  "FILE:2: key 'workers' is in section [daemon]; litblitd.conf has no sections" },
		{ "workers\n",
		  "FILE:1: syntax error: expected 'key = value' (lines are at most 198 characters)" },
	};
	char msg[LB_ERROR_MSG_MAX];
	lbd_config c;

	(void)state;
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		if (load_text(&c, cases[i].text, msg, sizeof msg) != -1)
			fail_msg("'%s' loaded", cases[i].text);
		if (strcmp(msg, cases[i].msg) != 0)
			fail_msg("'%s': got \"%s\", expected \"%s\"",
				 cases[i].text, msg, cases[i].msg);
	}
}

/* A flag's name in the message; a missing file; a folder. */
static void
test_set_as_and_files(void **state)
{
	lbd_config c;
	lb_error err;

	(void)state;
	lbd_config_defaults(&c, 0);
	assert_int_equal(lbd_config_set_as(&c, "workers", "--workers", "x",
					   &err), -1);
	assert_string_equal(err.msg, "--workers: 'x' is not an integer");
	assert_string_equal(err.field, "workers");
	assert_int_equal(lbd_config_load(&c, "/nonexistent/litblitd.conf",
					 &err), -1);
	assert_string_equal(err.msg,
			    "/nonexistent/litblitd.conf: cannot open: No such file or directory");
	assert_int_equal(lbd_config_load(&c, "/tmp", &err), -1);
	assert_string_equal(err.msg,
			    "/tmp: not a regular file (a FIFO, a device or a folder cannot be a config file)");
}

/* The cross-key checks. */
static void
test_check(void **state)
{
	lbd_config c;
	lb_error err;

	(void)state;
	lbd_config_defaults(&c, 0);
	assert_int_equal(lbd_config_set(&c, "listen", "0.0.0.0:8080", &err), 0);
	assert_int_equal(lbd_config_check(&c, &err), -1);
	assert_string_equal(err.field, "listen");
	assert_non_null(strstr(err.msg,
			       "listen: 0.0.0.0 is not a loopback address and no tokens_file is set"));
	assert_int_equal(lbd_config_set(&c, "allow_unauthenticated", "true",
					&err), 0);
	assert_int_equal(lbd_config_check(&c, &err), 0);
	c.state_dir[0] = '\0';
	assert_int_equal(lbd_config_check(&c, &err), -1);
	assert_string_equal(err.msg,
			    "state_dir: no state folder (set state_dir or --state-dir)");
}

/* public_url and webhook_secret: what each takes, and the refusals
 * naming the key. */
static void
test_urls_and_secrets(void **state)
{
	static const char *const bad_urls[] = {
		"ftp://x", "http://", "https://host/", "http://user@host",
		"http://host?x=1", "host:8080", NULL
	};
	static const char *const bad_secrets[] = {
		"abc", "whsec_", "whsec_short==", "whsec_!!!!AAAAAAAAAAAAAAAAAAAAAAAAAAAA", NULL
	};
	lbd_config c;
	lb_error err;

	(void)state;
	lbd_config_defaults(&c, 0);
	assert_string_equal(c.public_url, "");
	assert_int_equal(lbd_config_set(&c, "public_url",
					"https://render.example.org:8443/litblit", &err), 0);
	assert_string_equal(c.public_url, "https://render.example.org:8443/litblit");
	for (int i = 0; bad_urls[i] != NULL; i++) {
		lb_error_clear(&err);
		assert_int_equal(lbd_config_set(&c, "public_url", bad_urls[i], &err), -1);
		assert_string_equal(err.field, "public_url");
		assert_non_null(strstr(err.msg, "is not http://HOST[:PORT][/PATH]"));
	}
	assert_int_equal(lbd_config_set(&c, "webhook_secret",
					"whsec_AAECAwQFBgcICQoLDA0ODxAREhMUFRYXGBkaGxwdHh8=", &err), 0);
	for (int i = 0; bad_secrets[i] != NULL; i++) {
		lb_error_clear(&err);
		assert_int_equal(lbd_config_set(&c, "webhook_secret", bad_secrets[i], &err), -1);
		assert_string_equal(err.field, "webhook_secret");
		assert_non_null(strstr(err.msg, "must be whsec_ and the base64"));
	}
	assert_int_equal(lbd_config_set(&c, "webhook_hosts", "hooks.example.org, 10.0.0.7", &err), 0);
	assert_string_equal(c.webhook_hosts, "hooks.example.org, 10.0.0.7");
}

/* The job parameters the keys limit: max_k is params.k's limit,
 * max_frames frames'; a parameter no key limits has none. */
static void
test_param_max(void **state)
{
	lbd_config c;
	lb_error err;

	(void)state;
	lbd_config_defaults(&c, 0);
	assert_int_equal(lbd_config_param_max(&c, "params.k"), 4096);
	assert_int_equal(lbd_config_param_max(&c, "frames"), 2000);
	assert_int_equal(lbd_config_set(&c, "max_k", "12", &err), 0);
	assert_int_equal(lbd_config_set(&c, "max_frames", "7", &err), 0);
	assert_int_equal(lbd_config_param_max(&c, "params.k"), 12);
	assert_int_equal(lbd_config_param_max(&c, "frames"), 7);
	assert_int_equal(lbd_config_param_max(&c, "params.sigma"), INT_MAX);
	/* share of a queue */
	assert_int_equal(lbd_config_share(&c, 20), 10);
	assert_int_equal(lbd_config_share(&c, 1), 1);
	assert_int_equal(lbd_config_share(&c, 0), 0);
}

/* etc/litblitd.conf lists every key of the table once, commented out
 * ("#key = value", no space after '#'), with the table's default for a
 * --prefix=/usr --localstatedir=/var install; it names no other key. */
static void
test_conf_file_matches_table(void **state)
{
	const char *top = getenv("top_srcdir");
	char path[PATH_MAX], line[1024], def[PATH_MAX + 64];
	char seen[128][64];
	int nseen = 0, problems = 0, ln = 0;
	const char *key;
	FILE *f;

	(void)state;
	if (top == NULL || top[0] == '\0')
		top = LBD_SRCDIR;
	snprintf(path, sizeof path, "%s/etc/litblitd.conf", top);
	f = fopen(path, "r");
	if (f == NULL)
		fail_msg("%s: cannot open: %s", path, strerror(errno));
	while (fgets(line, sizeof line, f) != NULL) {
		char name[64], *v, *end;
		size_t n;
		int known = 0;

		ln++;
		line[strcspn(line, "\n")] = '\0';
		if (line[0] != '#' || !(line[1] >= 'a' && line[1] <= 'z'))
			continue;
		n = strspn(line + 1, "abcdefghijklmnopqrstuvwxyz_0123456789");
		v = line + 1 + n;
		v += strspn(v, " \t");
		if (*v != '=' || n >= sizeof name)
			continue;	/* prose, not a key's line */
		memcpy(name, line + 1, n);
		name[n] = '\0';
		v++;
		v += strspn(v, " \t");
		end = v + strlen(v);
		while (end > v && (end[-1] == ' ' || end[-1] == '\t'))
			*--end = '\0';
		for (int i = 0; i < nseen; i++)
			if (strcmp(seen[i], name) == 0) {
				printf("%s:%d: %s is listed twice\n", path, ln, name);
				problems++;
			}
		if (nseen < 128)
			snprintf(seen[nseen++], sizeof seen[0], "%s", name);
		for (size_t i = 0; (key = lbd_config_key_name(i)) != NULL; i++)
			known |= strcmp(key, name) == 0;
		if (!known) {
			printf("%s:%d: %s is not a key of src/server/conf.c's table\n",
			       path, ln, name);
			problems++;
			continue;
		}
		assert_int_equal(lbd_config_default_text(name, 1, &usr_dirs, def,
							 sizeof def, NULL), 0);
		if (strcmp(def, v) != 0) {
			printf("%s:%d: %s: the file says '%s', the table's default (src/server/conf.c) is '%s'\n",
			       path, ln, name, v, def);
			problems++;
		}
	}
	fclose(f);
	for (size_t i = 0; (key = lbd_config_key_name(i)) != NULL; i++) {
		int found = 0;

		for (int j = 0; j < nseen; j++)
			found |= strcmp(seen[j], key) == 0;
		if (!found) {
			assert_int_equal(lbd_config_default_text(key, 1, &usr_dirs,
								 def, sizeof def,
								 NULL), 0);
			printf("%s: %s is missing: the table's default is '%s' (add \"#%s = %s\")\n",
			       path, key, def, key, def);
			problems++;
		}
	}
	if (problems > 0)
		fail_msg("%s disagrees with src/server/conf.c's table in %d place%s",
			 path, problems, problems == 1 ? "" : "s");
}

int
main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_defaults),
		cmocka_unit_test(test_defaults_installed),
		cmocka_unit_test(test_default_texts),
		cmocka_unit_test(test_load),
		cmocka_unit_test(test_load_errors),
		cmocka_unit_test(test_set_as_and_files),
		cmocka_unit_test(test_check),
		cmocka_unit_test(test_param_max),
		cmocka_unit_test(test_urls_and_secrets),
		cmocka_unit_test(test_conf_file_matches_table),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
