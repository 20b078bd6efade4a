/* Reading an FMU's resource files (format: docs/fmus.md).
 *
 * resources/uvms_model.txt holds the arrays a core model is built from (counts, one double buffer,
 * one int buffer per core struct), by name; resources/uvms_variables.txt the FMU's variable table.
 * Both are read once at instantiation; anything malformed (a missing or unknown field, a count that
 * does not match, a number that does not parse, a truncated file) is refused with one line naming
 * the file, the line and the reason. Nothing here reads past what it allocated.
 */
#ifndef UVMS_FMU_RESOURCES_H
#define UVMS_FMU_RESOURCES_H

#include <stddef.h>

#define RESOURCES_ERROR_SIZE 512

/* The printf archetype of the messages: MinGW's C99 printf (%zu) where it is built with
 * __USE_MINGW_ANSI_STDIO, as the build does; the C library's elsewhere. */
#if defined(__MINGW32__)
#define UVMS_PRINTF gnu_printf
#else
#define UVMS_PRINTF printf
#endif

typedef struct {
    char *name;
    int is_int;
    size_t count;
    double *doubles; /* is_int == 0 */
    long *ints;      /* is_int == 1 */
} uvms_array;

typedef struct {
    char *kind; /* "plant", "controller", "reference" */
    size_t count;
    uvms_array *arrays;
} uvms_arrays;

/* One row of the variable table: value reference -> elements [first, first + count) of a signal. */
typedef struct {
    unsigned vr;
    char *name;   /* the variable's name in the model description */
    char *signal; /* the model's signal */
    size_t first, count;
    char causality;   /* 'i' input, 'o' output, 'p' parameter, 'x' independent (the signal "time") */
    char variability; /* 'f' fixed, 't' tunable, 'c' continuous */
    double *start;    /* count values, or NULL */
} uvms_variable;

typedef struct {
    char *token; /* the instantiation token (FMI 2.0 GUID) the FMU was built with */
    size_t count;
    uvms_variable *rows;
} uvms_variables;

/* Read resources/uvms_model.txt (``path``); 0 on success, else the reason in ``err``. */
int uvms_arrays_read(uvms_arrays *out, const char *path, char *err, size_t n);
void uvms_arrays_free(uvms_arrays *a);

/* The array named ``name`` with exactly ``count`` elements (any count if count == (size_t)-1), of the
 * given type; NULL with the reason in ``err`` when it is missing or of another size or type. */
const uvms_array *uvms_array_get(const uvms_arrays *a, const char *name, int is_int, size_t count, char *err,
                                 size_t n);

/* Read resources/uvms_variables.txt; value references must be 0, 1, 2, ... in order. */
int uvms_variables_read(uvms_variables *out, const char *path, char *err, size_t n);
void uvms_variables_free(uvms_variables *v);

/* The local path of a file: URI (RFC 8089, as FMI 2.0 gives fmuResourceLocation): file:///abs,
 * file://localhost/abs, file:/abs, %XX decoded; %00, a bad escape or another scheme is refused.
 * Returns a malloc'ed path, or NULL with the reason in ``err``. */
char *uvms_uri_to_path(const char *uri, char *err, size_t n);

#endif
