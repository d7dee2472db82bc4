/* The byte counter of the state dir's budget (store_budget.c sets the
 * budget and reads it): what the store's files write and remove is added
 * and taken off here; without a budget nothing is counted. Calls nothing
 * else of the store. */
#include <config.h>

#include "server/store/store_int.h"

#include <string.h>

void
lbd_store_count(lbd_store *s, uint64_t bytes)
{
	if (s->budget > 0)
		atomic_fetch_add(&s->used, bytes);
}

void
lbd_store_uncount(lbd_store *s, uint64_t bytes)
{
	uint64_t cur;

	if (s->budget == 0)
		return;
	cur = atomic_load(&s->used);
	while (!atomic_compare_exchange_weak(&s->used, &cur,
					     cur > bytes ? cur - bytes : 0))
		;
}

int
lbd_store_uncounted(const char *name)
{
	size_t n = strlen(name);

	return n > 10 && strncmp(name, "slurm-", 6) == 0 &&
	       strcmp(name + n - 4, ".out") == 0;
}
