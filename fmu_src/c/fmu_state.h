/* FMU states of the native FMUs, once for both wrappers (fmi2_wrapper.c, fmi3_wrapper.c): get, set,
 * free, serialize and deserialize, each checked by the guard first (guard.h).
 *
 * A stored state is kept serialized: the byte array that fmi*SerializeFMUState hands out is the
 * state itself, so a deserialized state and a stored one are the same thing and setting one is the
 * same code. The bytes (native byte order, fixed-width fields, x86_64 Linux and Windows alike):
 *
 *   "pcFMUst1"  the format (8 bytes)
 *   the model's instantiation token / GUID (length, then the characters): another model's or
 *   another build's bytes are refused
 *   the guard: its state (stepComplete, ...), start time, next step's start, terminate request
 *   the number of variables, then every variable's value (parameters, inputs, outputs)
 *   the model's own dynamic state (model.h: pc_model_save), to the last byte
 *
 * Each instance owns its stored states (a list): a state pointer is looked up there before it is
 * read, so a state of another instance, a freed one or any other pointer is refused with one
 * message and never dereferenced. Deserialized bytes are restored into a scratch model first: a
 * truncated, padded or foreign array is refused and the instance is not touched.
 *
 * States (both FMI versions): get, set, serialize, size and deserialize in instantiated,
 * initialization, step complete / Step Mode, step failed / Step Discarded and terminated; free also
 * in error. Setting a state restores the guard's state with it (a state stored in Step Mode at t
 * puts the instance back in Step Mode with its next step at t).
 */
#ifndef PC_FMU_STATE_H
#define PC_FMU_STATE_H

#include <stddef.h>

#include "guard.h"

#define PC_MASK_STATE (PC_INSTANTIATED | PC_INITIALIZATION | PC_STEP_COMPLETE | PC_STEP_FAILED | PC_TERMINATED)
#define PC_MASK_FREE_STATE (PC_MASK_STATE | PC_ERROR)

/* Writes values in order; with at == NULL it only counts (the same code gives the size and the bytes). */
typedef struct {
    unsigned char *at;
    size_t size;
} pc_writer;

/* Reads values in order; bad is set (and zeros returned) when the bytes run out. */
typedef struct {
    const unsigned char *at;
    size_t left;
    int bad;
} pc_reader;

void pc_put_double(pc_writer *w, double x);
void pc_put_count(pc_writer *w, size_t n);
double pc_get_double(pc_reader *r);
/* A count of items of item_size bytes each that must still fit in the bytes left (else bad, 0). */
size_t pc_get_count(pc_reader *r, size_t item_size);

/* The functions behind fmi2/fmi3 Get, Set, Free, SerializedSize, Serialize, DeSerialize. */
pc_status pc_state_get(pc_guard *g, const char *function, void **state);
pc_status pc_state_set(pc_guard *g, const char *function, void *state);
pc_status pc_state_free(pc_guard *g, const char *function, void **state);
pc_status pc_state_size(pc_guard *g, const char *function, void *state, size_t *size);
pc_status pc_state_serialize(pc_guard *g, const char *function, void *state, unsigned char *bytes, size_t size);
pc_status pc_state_deserialize(pc_guard *g, const char *function, const unsigned char *bytes, size_t size,
                                void **state);
/* On fmi*FreeInstance: the states the host did not free. */
void pc_state_free_all(pc_guard *g);

#endif
