/* lb_version: the release of the library that is loaded. */
#include "config.h"

#include <litblit/version.h>

const char *
lb_version(void)
{
	return PACKAGE_VERSION;
}
