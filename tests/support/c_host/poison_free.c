/* A free() for LD_PRELOAD that never frees: it overwrites the block with the 32-bit word 1 and leaks
 * it. Memory is then never reused, and whatever reads a freed block reads ones: a stale
 * std::shared_ptr control block, for one, reads use count 1 and weak count 1, so releasing it again
 * calls its destructor through a vtable pointer of 0x0000000100000001 and the process dies of SIGSEGV
 * at once, where the real heap goes on corrupted and may abort much later (tests/test_exit.py). */
#include <malloc.h>
#include <stddef.h>
#include <stdint.h>

void free(void *block)
{
    if (block) {
        uint32_t *word = block;
        size_t n = malloc_usable_size(block) / sizeof *word;
        for (size_t i = 0; i < n; i++)
            word[i] = 1;
    }
}
