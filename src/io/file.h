/* Whole-file reads with a size cap, atomic whole-file writes, and the
 * folders they go in. */
#ifndef LB_FILE_H
#define LB_FILE_H

#include <stddef.h>
#include <sys/types.h>

#include "core/error.h"

/* Read all of `path` into a malloc'd buffer (NUL-terminated past *len, for
 * text). Fails with LB_ELIMIT before reading when the file is over `max`
 * bytes, LB_EIO otherwise; every message names the path. On failure *buf
 * is untouched. */
int lb_file_read(const char *path, size_t max, unsigned char **buf,
		 size_t *len, lb_error *err);

/* The first bytes of `path`, up to `cap`, into the caller's buf (a file's
 * header): *len < cap when that is the whole file. 0, or -1 with LB_EIO
 * naming the path (it cannot be opened or read, or is a folder); *len is
 * then untouched. */
int lb_file_read_head(const char *path, void *buf, size_t cap, size_t *len,
		      lb_error *err);

/* Write `len` bytes to `path` atomically: a temporary file in the same
 * folder, fsync, rename over `path`, fsync of the folder. A reader sees
 * either the old file or the whole new one; on failure the temporary file
 * is gone. 0, or -1 with LB_ENOSPACE (disk full, quota) or LB_EIO, the
 * message naming the path. */
int lb_file_write_atomic(const char *path, const void *buf, size_t len,
			 lb_error *err);

/* For writers that make a file themselves (lb_anim): create an empty file
 * beside `path` with a unique name (".NAME.XXXXXX" in path's folder, mode
 * 0644, or path's mode when it exists) and store its name in *tmp
 * (malloc'd; the caller frees it). 0, or -1 with LB_ENOSPACE / LB_EIO
 * naming the path, *tmp untouched. */
int lb_file_temp_beside(const char *path, char **tmp, lb_error *err);

/* Put a finished temporary file from lb_file_temp_beside in place: fsync
 * it, rename it over `path`, fsync the folder. On failure the temporary
 * file is removed. 0, or -1 with LB_ENOSPACE / LB_EIO naming `path`. */
int lb_file_commit(const char *tmp, const char *path, lb_error *err);

/* mkdir -p: create `dir` and its missing parents with `mode` (less the
 * umask); folders that exist already are fine. 0, or -1 with LB_ENOSPACE
 * (disk full, quota), LB_EIO (ENOTDIR when a file is where a folder should
 * be) or LB_ENOMEM. The message says which folder: with `role` NULL,
 * "cannot create folder PATH: REASON", PATH the one that could not be
 * made; with a role such as "output folder", "cannot create ROLE 'DIR':
 * REASON", plus " at PATH" when PATH is a parent of DIR. Folders made
 * before a failure stay. */
int lb_file_mkdir_p(const char *dir, mode_t mode, const char *role,
		    lb_error *err);

#endif
