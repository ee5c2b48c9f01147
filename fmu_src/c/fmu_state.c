/* FMU states of the native FMUs (fmu_state.h): the byte format, the instance's list of its states. */
#include "fmu_state.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "pc_model_id.h"

#define PC_STATE_FORMAT "pcFMUst1"
#define PC_STATE_MAGIC 0x73746174u /* "stat": a live stored state */

typedef struct pc_stored {
    unsigned magic;
    struct pc_stored *next; /* the owner's next state */
    size_t size;
    unsigned char *bytes;
} pc_stored;

static void put(pc_writer *w, const void *data, size_t n)
{
    if (w->at)
        memcpy(w->at + w->size, data, n);
    w->size += n;
}

void pc_put_double(pc_writer *w, double x) { put(w, &x, sizeof x); }

void pc_put_count(pc_writer *w, size_t n)
{
    uint64_t x = n;
    put(w, &x, sizeof x);
}

static int get(pc_reader *r, void *data, size_t n)
{
    if (r->bad || r->left < n) {
        r->bad = 1;
        memset(data, 0, n);
        return 0;
    }
    memcpy(data, r->at, n);
    r->at += n, r->left -= n;
    return 1;
}

double pc_get_double(pc_reader *r)
{
    double x;
    get(r, &x, sizeof x);
    return x;
}

size_t pc_get_count(pc_reader *r, size_t item_size)
{
    uint64_t x;
    if (!get(r, &x, sizeof x))
        return 0;
    if (x > r->left / (item_size ? item_size : 1)) {
        r->bad = 1;
        return 0;
    }
    return (size_t) x;
}

/* The state check of every FMU state call; a Model Exchange instance has no FMU state (its description
 * says canGetAndSetFMUstate="false" under <ModelExchange>): refused as a missing capability. */
static int allowed(pc_guard *g, const char *function, int mask)
{
    if (g->model_exchange)
        return pc_unsupported(g, function, "canGetAndSetFMUstate is false for Model Exchange"), 0;
    return pc_allowed(g, function, mask);
}

/* The instance's whole state: format, token, guard, values, model. */
static void save(const pc_instance *m, pc_writer *w)
{
    const pc_guard *g = &m->guard;
    put(w, PC_STATE_FORMAT, 8);
    pc_put_count(w, strlen(PC_GUID));
    put(w, PC_GUID, strlen(PC_GUID));
    pc_put_count(w, (size_t) g->state);
    pc_put_double(w, g->start_time);
    pc_put_double(w, g->next_time);
    pc_put_count(w, (size_t) g->terminate_requested);
    pc_put_count(w, PC_N_VARIABLES);
    for (size_t i = 0; i < PC_N_VARIABLES; i++)
        pc_put_double(w, m->value[i]);
    pc_model_save(m->model, w);
}

/* The bytes read into a scratch instance (guard fields and values, a new model): 0, or why not. */
static const char *restore(pc_instance *scratch, const unsigned char *bytes, size_t size)
{
    pc_reader r = {bytes, size, 0};
    char format[8], token[64];
    size_t n, state;
    if (!get(&r, format, 8) || memcmp(format, PC_STATE_FORMAT, 8) != 0)
        return "the bytes are not an FMU state of a pneucosim FMU (format " PC_STATE_FORMAT ")";
    n = pc_get_count(&r, 1);
    if (n != strlen(PC_GUID) || n > sizeof token || !get(&r, token, n) || memcmp(token, PC_GUID, n) != 0)
        return r.bad ? "the bytes end early (truncated)" : "the bytes are a state of another model or build (not "
                                                          PC_GUID ")";
    state = pc_get_count(&r, 0);
    scratch->guard.start_time = pc_get_double(&r);
    scratch->guard.next_time = pc_get_double(&r);
    scratch->guard.terminate_requested = pc_get_count(&r, 0) != 0;
    if (r.bad)
        return "the bytes end early (truncated)";
    if (!(state & PC_MASK_STATE) || (state & (state - 1)))
        return "the bytes hold no valid instance state";
    scratch->guard.state = (int) state;
    if (pc_get_count(&r, 8) != PC_N_VARIABLES)
        return r.bad ? "the bytes end early (truncated)" : "the bytes hold another number of variables";
    for (size_t i = 0; i < PC_N_VARIABLES; i++)
        scratch->value[i] = pc_get_double(&r);
    scratch->model = pc_model_new();
    if (!scratch->model)
        return "out of memory";
    if (pc_model_restore(scratch->model, &r) != 0 || r.bad)
        return r.bad ? "the bytes end early (truncated)" : "the model's part of the bytes is inconsistent";
    if (r.left)
        return "the bytes go on after the state's end (not one whole state)";
    return NULL;
}

static void drop(void *model)
{
    if (model)
        pc_model_free(model);
}

static pc_stored *find(pc_guard *g, void *state)
{
    for (pc_stored *s = ((pc_instance *) g)->states; s; s = s->next)
        if (s == state)
            return s;
    return NULL;
}

/* The stored state behind a state argument of this instance, or NULL after one message. */
static pc_stored *owned(pc_guard *g, const char *function, void *state)
{
    pc_stored *s = state ? find(g, state) : NULL;
    if (!s)
        pc_refuse(g, "%s: %s", function, state ? "the FMU state is not one of this instance (another instance's, "
                  "freed, or no state)" : "the FMU state is NULL");
    return s;
}

/* A new stored state with a copy of size bytes, in the instance's list; NULL when out of memory. */
static pc_stored *add(pc_guard *g, const unsigned char *bytes, size_t size)
{
    pc_instance *m = (pc_instance *) g;
    pc_stored *s = malloc(sizeof *s);
    unsigned char *copy = malloc(size ? size : 1);
    if (!s || !copy) {
        free(s), free(copy);
        return NULL;
    }
    if (bytes)
        memcpy(copy, bytes, size);
    s->magic = PC_STATE_MAGIC, s->size = size, s->bytes = copy, s->next = m->states;
    m->states = s;
    return s;
}

pc_status pc_state_get(pc_guard *g, const char *function, void **state)
{
    pc_instance *m = (pc_instance *) g;
    pc_writer count = {NULL, 0}, w;
    pc_stored *s;
    if (!allowed(g, function, PC_MASK_STATE))
        return PC_STATUS_ERROR;
    if (!state)
        return pc_refuse(g, "%s: the FMUState pointer is NULL", function), PC_STATUS_ERROR;
    if (*state && !owned(g, function, *state))
        return PC_STATUS_ERROR;
    save(m, &count);
    s = *state;
    if (s && s->size != count.size) {  /* reuse it, with room for this state */
        unsigned char *bytes = realloc(s->bytes, count.size);
        if (!bytes)
            return pc_log(g, PC_STATUS_ERROR, "%s: out of memory", function), PC_STATUS_ERROR;
        s->bytes = bytes, s->size = count.size;
    } else if (!s && !(s = add(g, NULL, count.size))) {
        return pc_log(g, PC_STATUS_ERROR, "%s: out of memory", function), PC_STATUS_ERROR;
    }
    w.at = s->bytes, w.size = 0;
    save(m, &w);
    *state = s;
    return PC_STATUS_OK;
}

pc_status pc_state_set(pc_guard *g, const char *function, void *state)
{
    pc_instance *m = (pc_instance *) g, scratch;
    pc_stored *s;
    const char *why;
    void *old;
    if (!allowed(g, function, PC_MASK_STATE) || !(s = owned(g, function, state)))
        return PC_STATUS_ERROR;
    memset(&scratch, 0, sizeof scratch);
    why = restore(&scratch, s->bytes, s->size);  /* the bytes were checked when stored: only memory fails */
    if (why) {
        drop(scratch.model);
        return pc_log(g, PC_STATUS_ERROR, "%s: %s", function, why), PC_STATUS_ERROR;
    }
    old = m->model;
    m->model = scratch.model;
    pc_model_free(old);
    memcpy(m->value, scratch.value, sizeof m->value);
    pc_restore(g, &scratch.guard);
    return PC_STATUS_OK;
}

pc_status pc_state_free(pc_guard *g, const char *function, void **state)
{
    pc_instance *m = (pc_instance *) g;
    pc_stored *s;
    if (!allowed(g, function, PC_MASK_FREE_STATE))
        return PC_STATUS_ERROR;
    if (!state)
        return pc_refuse(g, "%s: the FMUState pointer is NULL", function), PC_STATUS_ERROR;
    if (!*state)
        return PC_STATUS_OK;  /* FMI: freeing NULL does nothing */
    if (!(s = owned(g, function, *state)))
        return PC_STATUS_ERROR;
    for (pc_stored **at = (pc_stored **) &m->states; *at; at = &(*at)->next) {
        if (*at == s) {
            *at = s->next;
            break;
        }
    }
    s->magic = 0;
    free(s->bytes);
    free(s);
    *state = NULL;
    return PC_STATUS_OK;
}

pc_status pc_state_size(pc_guard *g, const char *function, void *state, size_t *size)
{
    pc_stored *s;
    if (!allowed(g, function, PC_MASK_STATE) || !(s = owned(g, function, state)))
        return PC_STATUS_ERROR;
    if (!size)
        return pc_refuse(g, "%s: the size pointer is NULL", function), PC_STATUS_ERROR;
    *size = s->size;
    return PC_STATUS_OK;
}

pc_status pc_state_serialize(pc_guard *g, const char *function, void *state, unsigned char *bytes, size_t size)
{
    pc_stored *s;
    if (!allowed(g, function, PC_MASK_STATE) || !(s = owned(g, function, state)))
        return PC_STATUS_ERROR;
    if (!bytes || size != s->size)
        return pc_refuse(g, "%s: %s (the state has %lu bytes)", function, bytes ? "size is not the serialized "
                         "state's size" : "the byte array is NULL", (unsigned long) s->size), PC_STATUS_ERROR;
    memcpy(bytes, s->bytes, size);
    return PC_STATUS_OK;
}

pc_status pc_state_deserialize(pc_guard *g, const char *function, const unsigned char *bytes, size_t size,
                                void **state)
{
    pc_instance scratch;
    const char *why;
    pc_stored *s;
    if (!allowed(g, function, PC_MASK_STATE))
        return PC_STATUS_ERROR;
    if (!bytes || !state)
        return pc_refuse(g, "%s: the %s is NULL", function, bytes ? "FMUState pointer" : "byte array"), PC_STATUS_ERROR;
    if (*state && !owned(g, function, *state))
        return PC_STATUS_ERROR;
    memset(&scratch, 0, sizeof scratch);
    why = restore(&scratch, bytes, size);
    drop(scratch.model);
    if (why)
        return pc_refuse(g, "%s: %s", function, why), PC_STATUS_ERROR;
    s = *state;
    if (s) {
        unsigned char *copy = realloc(s->bytes, size);
        if (!copy)
            return pc_log(g, PC_STATUS_ERROR, "%s: out of memory", function), PC_STATUS_ERROR;
        memcpy(copy, bytes, size);
        s->bytes = copy, s->size = size;
    } else if (!(s = add(g, bytes, size))) {
        return pc_log(g, PC_STATUS_ERROR, "%s: out of memory", function), PC_STATUS_ERROR;
    }
    *state = s;
    return PC_STATUS_OK;
}

void pc_state_free_all(pc_guard *g)
{
    pc_instance *m = (pc_instance *) g;
    while (m->states) {
        pc_stored *s = m->states;
        m->states = s->next;
        free(s->bytes);
        free(s);
    }
}
