/* rm -rf for the tests' temporary folders, shared by the cmocka unit
 * tests (testutil.h) and the fuzz harnesses (which do not link cmocka). */
#ifndef LB_TESTS_RM_RF_H
#define LB_TESTS_RM_RF_H

#include <dirent.h>
#include <limits.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Remove a file or a folder and everything below it (test temp dirs). */
static inline void
tu_rm_rf(const char *path)
{
	struct stat st;
	DIR *d;
	struct dirent *de;

	if (lstat(path, &st) < 0)
		return;
	if (!S_ISDIR(st.st_mode)) {
		unlink(path);
		return;
	}
	d = opendir(path);
	while (d != NULL && (de = readdir(d)) != NULL) {
		char p[PATH_MAX];

		if (strcmp(de->d_name, ".") == 0 || strcmp(de->d_name, "..") == 0)
			continue;
		if (snprintf(p, sizeof p, "%s/%s", path, de->d_name) >= (int)sizeof p)
			continue;
		tu_rm_rf(p);
	}
	if (d != NULL)
		closedir(d);
	rmdir(path);
}

#endif
