/* Process-wide allocator policy for the programs that render frames. */
#ifndef LB_HEAP_H
#define LB_HEAP_H

/* Every frame allocates and frees buffers of several MiB (decoded maps,
 * guidance, layers). Above glibc's mmap threshold each one is a fresh
 * mapping whose pages fault in one by one, which costs more than the
 * rendering on a virtual machine (a 1024^2 map's decode + guide: 114 ms
 * cold, 24 ms warm). This keeps them in the heap. Call once at the start
 * of main, before any thread; a no-op outside glibc. */
void lb_heap_tune(void);

#endif
