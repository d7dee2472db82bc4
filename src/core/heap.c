/* lb_heap_tune, lb_heap_hugepages: glibc malloc policy for frame-sized
 * buffers; lb_heap_in_use: what of the heap is live. */
#include "heap.h"

#include <stdint.h>
#include <stdlib.h>
#include <sys/mman.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#define HEAP_MMAP_THRESHOLD ((size_t)256 << 20)
#define HEAP_TRIM_THRESHOLD ((size_t)512 << 20)
#define HUGE_PAGE ((uintptr_t)2 << 20)

void
lb_heap_tune(void)
{
#ifdef __GLIBC__
	mallopt(M_MMAP_THRESHOLD, (int)HEAP_MMAP_THRESHOLD);
	mallopt(M_TRIM_THRESHOLD, (int)HEAP_TRIM_THRESHOLD);
#endif
}

void
lb_heap_hugepages(size_t bytes)
{
#if defined(__GLIBC__) && defined(MADV_HUGEPAGE)
	unsigned char *p;
	uintptr_t a, e;

	/* below the mmap threshold, so the block comes from the heap, and
	 * below the trim threshold, so freeing it keeps the heap's top */
	if (bytes > HEAP_MMAP_THRESHOLD - HUGE_PAGE)
		bytes = HEAP_MMAP_THRESHOLD - HUGE_PAGE;
	mallopt(M_ARENA_MAX, 1);
	p = malloc(bytes);
	if (p == NULL)
		return;
	a = ((uintptr_t)p + HUGE_PAGE - 1) & ~(HUGE_PAGE - 1);
	e = ((uintptr_t)p + bytes) & ~(HUGE_PAGE - 1);
	if (e > a)
		(void)madvise((void *)a, e - a, MADV_HUGEPAGE);	/* a hint */
	free(p);
#else
	(void)bytes;
#endif
}

size_t
lb_heap_in_use(void)
{
#if defined(__GLIBC__) && (__GLIBC__ > 2 || __GLIBC_MINOR__ >= 33)
	struct mallinfo2 mi = mallinfo2();

	return mi.uordblks + mi.hblkhd;
#else
	return 0;
#endif
}
