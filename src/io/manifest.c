/* The job fingerprint of a folder's frames and its manifest (manifest.h):
 * SHA-256 by nettle, the document by jansson, the exclusive creation by
 * link(2). */
#include "io/manifest.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <nettle/sha2.h>

#include "io/file.h"
#include "io/job.h"

/* The canonical form's version: bump it when the same job document starts
 * giving other pixels, so that older frames count as another job's. */
#define CANON_TAG "litblit-frames-1\n"

static void
digest_text(const uint8_t d[SHA256_DIGEST_SIZE], char out[LB_DIGEST_SIZE])
{
	static const char hex[] = "0123456789abcdef";

	memcpy(out, "sha256:", 7);
	for (int i = 0; i < SHA256_DIGEST_SIZE; i++) {
		out[7 + 2 * i] = hex[d[i] >> 4];
		out[8 + 2 * i] = hex[d[i] & 15];
	}
	out[7 + 2 * SHA256_DIGEST_SIZE] = '\0';
}

int
lb_file_sha256(const char *path, char out[LB_DIGEST_SIZE], lb_error *err)
{
	struct sha256_ctx ctx;
	uint8_t d[SHA256_DIGEST_SIZE];
	unsigned char buf[1 << 16];
	int fd = open(path, O_RDONLY | O_CLOEXEC);

	if (fd < 0)
		return lb_error_set(err, LB_EIO, NULL, "cannot open %s: %s", path,
				    LB_STRERROR(errno));
	sha256_init(&ctx);
	for (;;) {
		ssize_t n = read(fd, buf, sizeof buf);

		if (n == 0)
			break;
		if (n < 0) {
			int e = errno;

			if (e == EINTR)
				continue;
			close(fd);
			return lb_error_set(err, LB_EIO, NULL,
					    "cannot read %s: %s", path,
					    LB_STRERROR(e));
		}
		sha256_update(&ctx, (size_t)n, buf);
	}
	close(fd);
	sha256_digest(&ctx, sizeof d, d);
	digest_text(d, out);
	return 0;
}

/* Replace the references in doc[key] (a string: refs[0]; or a list, one
 * per ref) by their files' digests. */
static int
hash_refs(json_t *obj, const char *key, char *const *refs, int n,
	  lb_error *err)
{
	json_t *v = json_object_get(obj, key);
	char dg[LB_DIGEST_SIZE];

	if (v == NULL || n <= 0)
		return 0;
	if (json_is_string(v)) {
		if (lb_file_sha256(refs[0], dg, err) < 0)
			return -1;
		return json_object_set_new(obj, key, json_string(dg)) == 0 ? 0 :
		       lb_error_nomem(err, "manifest");
	}
	for (int i = 0; i < n && i < (int)json_array_size(v); i++) {
		if (lb_file_sha256(refs[i], dg, err) < 0)
			return -1;
		if (json_array_set_new(v, (size_t)i, json_string(dg)) != 0)
			return lb_error_nomem(err, "manifest");
	}
	return 0;
}

json_t *
lb_manifest_new(const lb_spec *spec, lb_error *err)
{
	json_t *job = lb_job_to_json(spec), *out, *guide, *output;
	struct sha256_ctx ctx;
	uint8_t d[SHA256_DIGEST_SIZE];
	char fp[LB_DIGEST_SIZE], *text;

	if (job == NULL) {
		lb_error_nomem(err, "manifest");
		return NULL;
	}
	/* what does not change a frame's pixels */
	json_object_del(job, "name");
	json_object_del(job, "fps");
	json_object_del(job, "layers");
	if ((output = json_object_get(job, "output")) != NULL)
		json_object_del(output, "compression");
	/* the inputs by their bytes, not their paths */
	guide = json_object_get(job, "guide");
	if ((spec->exemplar != NULL &&
	     hash_refs(job, "exemplar", &spec->exemplar, 1, err) < 0) ||
	    (spec->exemplar_normals != NULL &&
	     hash_refs(job, "exemplar_normals", &spec->exemplar_normals, 1,
		       err) < 0) ||
	    hash_refs(job, "normals", spec->normals, spec->n_normals, err) < 0 ||
	    (guide != NULL &&
	     hash_refs(guide, "position", spec->position, spec->n_position,
		       err) < 0)) {
		json_decref(job);
		return NULL;
	}
	text = json_dumps(job, JSON_COMPACT | JSON_SORT_KEYS);
	if (text == NULL) {
		json_decref(job);
		lb_error_nomem(err, "manifest");
		return NULL;
	}
	sha256_init(&ctx);
	sha256_update(&ctx, strlen(CANON_TAG), (const uint8_t *)CANON_TAG);
	sha256_update(&ctx, strlen(text), (const uint8_t *)text);
	sha256_digest(&ctx, sizeof d, d);
	free(text);
	digest_text(d, fp);
	out = json_pack("{s:i,s:s,s:f,s:o}", "litblit_frames", 1,
			"fingerprint", fp, "fps", spec->fps, "job", job);
	if (out == NULL)
		lb_error_nomem(err, "manifest");
	return out;
}

/* DIR/litblit.json, malloc'd; NULL with err. */
static char *
manifest_path(const char *dir, lb_error *err)
{
	size_t dl = strlen(dir), n = dl + sizeof LB_MANIFEST_NAME + 1;
	const char *sep = dl > 0 && dir[dl - 1] == '/' ? "" : "/";
	char *p = malloc(n);
	int r;

	if (p == NULL) {
		lb_error_nomem(err, "path");
		return NULL;
	}
	r = snprintf(p, n, "%s%s%s", dir, sep, LB_MANIFEST_NAME);
	if (r < 0 || (size_t)r >= n) {
		free(p);
		lb_error_set(err, LB_EINTERNAL, NULL, "manifest path too long");
		return NULL;
	}
	return p;
}

/* Read and parse the manifest at path: 1 and *doc (a new reference) when
 * it is there, 0 when there is none, -1 with err (LB_EFORMAT: not a
 * manifest). */
static int
read_manifest(const char *path, json_t **doc, lb_error *err)
{
	unsigned char *text = NULL;
	size_t len = 0;
	json_error_t jerr;
	json_t *d, *fp;

	if (access(path, F_OK) != 0 && errno == ENOENT)
		return 0;
	if (lb_file_read(path, LB_MANIFEST_MAX_BYTES, &text, &len, err) < 0)
		return -1;
	d = json_loadb((const char *)text, len, 0, &jerr);
	free(text);
	fp = d != NULL ? json_object_get(d, "fingerprint") : NULL;
	if (fp == NULL || !json_is_string(fp) ||
	    json_integer_value(json_object_get(d, "litblit_frames")) != 1) {
		json_decref(d);
		return lb_error_set(err, LB_EFORMAT, NULL,
				    "%s: not a litblit frames manifest", path);
	}
	*doc = d;
	return 1;
}

/* The first key path where job documents a and b differ ("params.k",
 * "exemplar"), descending into objects; "" when none is found. */
static void
first_diff(const json_t *a, const json_t *b, const char *prefix, char *out,
	   size_t cap)
{
	const char *key;
	json_t *va;

	out[0] = '\0';
	if (!json_is_object(a) || !json_is_object(b))
		return;
	json_object_foreach((json_t *)a, key, va) {
		json_t *vb = json_object_get(b, key);
		char path[128];

		if (vb != NULL && json_equal(va, vb))
			continue;
		snprintf(path, sizeof path, "%s%s%s", prefix,
			 prefix[0] != '\0' ? "." : "", key);
		if (vb != NULL && json_is_object(va) && json_is_object(vb)) {
			first_diff(va, vb, path, out, cap);
			if (out[0] != '\0')
				return;
		}
		snprintf(out, cap, "%s", path);
		return;
	}
	json_object_foreach((json_t *)b, key, va)
		if (json_object_get(a, key) == NULL) {
			snprintf(out, cap, "%s%s%s", prefix,
				 prefix[0] != '\0' ? "." : "", key);
			return;
		}
}

/* A file name a render writes: STEM_DIGITS.png, STEM "frame" or a layer's
 * name. */
static int
is_frame_name(const char *name)
{
	for (int l = 0; l < LB_NLAYERS; l++) {
		const char *stem = l == LB_LAYER_FINAL ? "frame" :
				   lb_layer_name((lb_layer)l);
		size_t sl = strlen(stem);
		const char *p = name + sl;

		if (strncmp(name, stem, sl) != 0 || *p != '_')
			continue;
		p++;
		if (*p < '0' || *p > '9')
			continue;
		while (*p >= '0' && *p <= '9')
			p++;
		if (strcmp(p, ".png") == 0)
			return 1;
	}
	return 0;
}

/* The first frame file in dir into name (cap bytes): 1, 0 when none, -1
 * with err. */
static int
find_frame(const char *dir, char *name, size_t cap, lb_error *err)
{
	DIR *d = opendir(dir);
	struct dirent *de;
	int found = 0;

	if (d == NULL)
		return lb_error_set(err, LB_EIO, NULL, "cannot open folder %s: %s",
				    dir, LB_STRERROR(errno));
	while ((de = readdir(d)) != NULL)
		if (is_frame_name(de->d_name)) {
			snprintf(name, cap, "%s", de->d_name);
			found = 1;
			break;
		}
	closedir(d);
	return found;
}

/* Remove every frame file in dir (a folder taken over from another job:
 * none of its frames may stay beside the new job's, to be skipped as
 * finished or encoded with them). 0, or -1 with err naming the file. */
static int
remove_frames(const char *dir, lb_error *err)
{
	DIR *d = opendir(dir);
	struct dirent *de;
	int rc = 0;

	if (d == NULL)
		return lb_error_set(err, LB_EIO, NULL, "cannot open folder %s: %s",
				    dir, LB_STRERROR(errno));
	while (rc == 0 && (de = readdir(d)) != NULL) {
		if (!is_frame_name(de->d_name))
			continue;
		if (unlinkat(dirfd(d), de->d_name, 0) < 0 && errno != ENOENT)
			rc = lb_error_set(err, LB_EIO, NULL,
					  "cannot remove %s/%s (a frame of another job): %s",
					  dir, de->d_name, LB_STRERROR(errno));
	}
	closedir(d);
	return rc;
}

/* Write text to path: exclusive (fails with EEXIST into *exists = 1 when
 * a file is there) or replacing it; both atomic. */
static int
write_manifest(const char *path, const char *text, int exclusive,
	       int *exists, lb_error *err)
{
	char *tmp = NULL;
	size_t len = strlen(text);
	int fd, rc = 0;

	*exists = 0;
	if (!exclusive)
		return lb_file_write_atomic(path, text, len, err);
	if (lb_file_temp_beside(path, &tmp, err) < 0)
		return -1;
	fd = open(tmp, O_WRONLY | O_CLOEXEC);
	if (fd < 0) {
		rc = lb_error_set(err, LB_EIO, NULL, "cannot write %s: %s", path,
				  LB_STRERROR(errno));
		goto out;
	}
	for (size_t off = 0; off < len && rc == 0;) {
		ssize_t n = write(fd, text + off, len - off);

		if (n < 0 && errno == EINTR)
			continue;
		if (n < 0)
			rc = lb_error_set(err, errno == ENOSPC || errno == EDQUOT ?
					  LB_ENOSPACE : LB_EIO, NULL,
					  "cannot write %s: %s", path,
					  LB_STRERROR(errno));
		else
			off += (size_t)n;
	}
	if (rc == 0 && fsync(fd) < 0)
		rc = lb_error_set(err, LB_EIO, NULL, "cannot write %s: %s", path,
				  LB_STRERROR(errno));
	close(fd);
	if (rc == 0 && link(tmp, path) < 0) {
		if (errno == EEXIST)
			*exists = 1;
		else
			rc = lb_error_set(err, LB_EIO, NULL,
					  "cannot create %s: %s", path,
					  LB_STRERROR(errno));
	}
out:
	unlink(tmp);
	free(tmp);
	return rc;
}

int
lb_manifest_claim(const char *dir, const json_t *manifest, int overwrite,
		  lb_error *err)
{
	char *path = manifest_path(dir, err), *text = NULL, diff[128], frame[256];
	const char *want = json_string_value(json_object_get(manifest,
							      "fingerprint"));
	json_t *have = NULL;
	int rc = -1, r, exists;

	if (path == NULL)
		return -1;
	text = json_dumps(manifest, JSON_INDENT(2) | JSON_SORT_KEYS);
	if (text == NULL || want == NULL) {
		lb_error_nomem(err, "manifest");
		goto out;
	}
	/* at most three times: a run that lost the race to create it, or
	 * saw frames appear before the manifest it had not yet seen, reads
	 * the winner's */
	for (int round = 0; round < 3; round++) {
		lb_error rerr;

		lb_error_clear(&rerr);
		r = read_manifest(path, &have, &rerr);
		if (r < 0 && rerr.code != LB_EFORMAT) {
			*err = rerr;
			goto out;
		}
		if (r > 0) {
			const char *got = json_string_value(
				json_object_get(have, "fingerprint"));

			if (strcmp(got, want) == 0) {
				/* the same job: keep it, or update its fps */
				rc = json_equal(have, (json_t *)manifest) ? 0 :
				     write_manifest(path, text, 0, &exists, err);
				goto out;
			}
		}
		if (r != 0) {
			/* another job's, or no manifest at all */
			if (overwrite) {
				/* the frames first: a run stopped in between
				 * leaves the old manifest and no frames */
				if (remove_frames(dir, err) == 0)
					rc = write_manifest(path, text, 0, &exists,
							    err);
				goto out;
			}
			if (r < 0) {
				lb_error_set(err, LB_EINVAL, NULL,
					     "output folder '%s': its %s is not a litblit frames manifest, so its frames may belong to another job",
					     dir, LB_MANIFEST_NAME);
				goto out;
			}
			first_diff(json_object_get(have, "job"),
				   json_object_get(manifest, "job"), "", diff,
				   sizeof diff);
			lb_error_set(err, LB_EINVAL, NULL,
				     "output folder '%s': its frames belong to another job (%s%s)",
				     dir, diff[0] != '\0' ? diff : "the fingerprint",
				     " differs");
			goto out;
		}
		/* none: a folder of frames without one is an older litblit's,
		 * or its manifest was removed */
		if (overwrite) {
			if (remove_frames(dir, err) < 0)
				goto out;
		} else {
			r = find_frame(dir, frame, sizeof frame, err);
			if (r < 0)
				goto out;
			/* a run of a job that made the manifest since it was
			 * read may have written those frames: read it again */
			if (r > 0 && access(path, F_OK) == 0)
				continue;
			if (r > 0) {
				lb_error_set(err, LB_EINVAL, NULL,
					     "output folder '%s': it holds frames (%s) but no %s saying which job they belong to (an older litblit's, or it was removed)",
					     dir, frame, LB_MANIFEST_NAME);
				goto out;
			}
		}
		if (write_manifest(path, text, 1, &exists, err) < 0)
			goto out;
		if (!exists) {
			rc = 0;
			goto out;
		}
	}
	lb_error_set(err, LB_EIO, NULL, "%s: changed while it was read", path);
out:
	json_decref(have);
	free(text);
	free(path);
	return rc;
}

int
lb_manifest_fps(const char *dir, double *fps, lb_error *err)
{
	char *path = manifest_path(dir, err);
	json_t *doc = NULL, *v;
	int r;

	if (path == NULL)
		return -1;
	r = read_manifest(path, &doc, err);
	if (r > 0) {
		v = json_object_get(doc, "fps");
		if (!json_is_number(v) || json_number_value(v) <= 0) {
			r = lb_error_set(err, LB_EFORMAT, NULL,
					 "%s: fps: not a positive number", path);
		} else {
			*fps = json_number_value(v);
		}
	}
	json_decref(doc);
	free(path);
	return r;
}
