/* Process-wide allocator policy for the programs that render frames (the
 * CLI, the daemon, the bench): how the core's frame-sized buffers are
 * best allocated. No I/O; in the core, the one layer every program
 * reaches, and the one core file that touches the process (malloc's
 * settings), only when a program's main calls it. */
#ifndef LB_HEAP_H
#define LB_HEAP_H

#include <stddef.h>

/* Every frame allocates and frees buffers of several MiB (decoded maps,
 * guidance, layers). Above glibc's mmap threshold each one is a fresh
 * mapping whose pages fault in one by one, which costs more than the
 * rendering on a virtual machine (a 1024^2 map's decode + guide: 114 ms
 * cold, 24 ms warm). This keeps them in the heap. Call once at the start
 * of main, before any thread; a no-op outside glibc. */
void lb_heap_tune(void);

/* For a process that renders one job from a cold start (the CLI): every
 * first touch of a 4 KiB page is a fault, and on a virtual machine faults
 * cost ~10 us each, as much as decoding, preparing and clustering the job
 * together. This reserves `bytes` (at most 254 MiB) at the bottom of the
 * heap advised for transparent huge pages (MADV_HUGEPAGE: one fault per
 * 2 MiB), and makes every thread allocate from that heap (one malloc
 * arena; frames allocate a few large blocks, so the lock is not
 * contended). Address space only: memory is used when touched. Call after
 * lb_heap_tune, before any thread. A hint: without THP (or outside glibc)
 * nothing changes. */
void lb_heap_hugepages(size_t bytes);

/* The bytes the allocator has handed out and not got back, over every
 * arena, mmapped blocks included (glibc's mallinfo2: it walks the free
 * lists, so for a metrics scrape, not a hot path). Unlike the RSS it does
 * not count freed memory the heap keeps, so it grows with a leak and not
 * with fragmentation. 0 outside glibc. */
size_t lb_heap_in_use(void);

#endif
