/* Reading an FMU's resource files: the model arrays and the variable table (docs/fmus.md). */
#include "resources.h"

#include <errno.h>
#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_FILE_BYTES (512L << 20) /* a resource file larger than this is refused, not read */

static char *copy_string(const char *s) {
    size_t n = strlen(s) + 1;
    char *c = (char *)malloc(n);
    if (c) memcpy(c, s, n);
    return c;
}

/* ------------------------------------------------------------------ tokens of a whole file */
typedef struct {
    char *text;     /* the file, NUL-terminated */
    char *at;       /* next character */
    long line;      /* line of the last token */
    const char *path;
    char token[128];
} reader;

static int open_reader(reader *r, const char *path, char *err, size_t n) {
    memset(r, 0, sizeof *r);
    r->path = path;
    r->line = 1;
    FILE *f = fopen(path, "rb");
    if (!f) {
        snprintf(err, n, "%s: cannot be opened (%s)", path, strerror(errno));
        return 1;
    }
    long size = -1;
    if (fseek(f, 0, SEEK_END) == 0) size = ftell(f);
    if (size < 0 || size > MAX_FILE_BYTES || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        snprintf(err, n, "%s: cannot be read (size %ld)", path, size);
        return 1;
    }
    r->text = (char *)malloc((size_t)size + 1);
    if (!r->text) {
        fclose(f);
        snprintf(err, n, "%s: out of memory reading %ld bytes", path, size);
        return 1;
    }
    size_t got = fread(r->text, 1, (size_t)size, f);
    fclose(f);
    if (got != (size_t)size) {
        snprintf(err, n, "%s: read %zu of %ld bytes", path, got, size);
        free(r->text);
        r->text = NULL;
        return 1;
    }
    r->text[size] = 0;
    if (memchr(r->text, 0, (size_t)size)) {
        snprintf(err, n, "%s: not a text file (it holds a NUL byte)", path);
        free(r->text);
        r->text = NULL;
        return 1;
    }
    r->at = r->text;
    return 0;
}

/* The next whitespace-separated token (into r->token), or 0 at the end of the file. */
static int next_token(reader *r, char *err, size_t n) {
    while (*r->at == ' ' || *r->at == '\t' || *r->at == '\r' || *r->at == '\n') {
        if (*r->at == '\n') r->line++;
        r->at++;
    }
    if (!*r->at) return 0;
    size_t k = 0;
    while (*r->at && *r->at != ' ' && *r->at != '\t' && *r->at != '\r' && *r->at != '\n') {
        if (k + 1 >= sizeof r->token) {
            snprintf(err, n, "%s: line %ld: a token longer than %zu characters", r->path, r->line, sizeof r->token - 1);
            return -1;
        }
        r->token[k++] = *r->at++;
    }
    r->token[k] = 0;
    return 1;
}

static int expect_token(reader *r, const char *what, char *err, size_t n) {
    int got = next_token(r, err, n);
    if (got == 0) snprintf(err, n, "%s: line %ld: the file ends where %s was expected (truncated?)", r->path, r->line,
                           what);
    return got == 1 ? 0 : 1;
}

/* strtod in the C notation whatever the host's locale (a host may set LC_NUMERIC to a decimal comma). */
static int parse_double(const char *s, double *out) {
    char buf[sizeof ((reader *)0)->token];
    const char *point = localeconv()->decimal_point;
    if (point && point[0] && strcmp(point, ".") != 0 && strlen(point) == 1) {
        size_t k = 0;
        for (; s[k] && k + 1 < sizeof buf; k++) buf[k] = s[k] == '.' ? point[0] : s[k];
        buf[k] = 0;
        s = buf;
    }
    char *end = NULL;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || isnan(v) || (errno == ERANGE && isfinite(v) && v != 0.0)) return 1;
    *out = v; /* an underflow to 0 or a subnormal is the value Python wrote */
    return 0;
}

static int parse_long(const char *s, long *out) {
    char *end = NULL;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end || errno == ERANGE) return 1;
    *out = v;
    return 0;
}

static int parse_size(reader *r, const char *what, size_t *out, char *err, size_t n) {
    long v;
    if (expect_token(r, what, err, n)) return 1;
    if (parse_long(r->token, &v) || v < 0 || v > (1L << 28)) {
        snprintf(err, n, "%s: line %ld: %s: expected a count, found '%s'", r->path, r->line, what, r->token);
        return 1;
    }
    *out = (size_t)v;
    return 0;
}

static int header(reader *r, const char *magic, char *err, size_t n) {
    if (expect_token(r, magic, err, n)) return 1;
    if (strcmp(r->token, magic) != 0) {
        snprintf(err, n, "%s: line %ld: expected '%s 1', found '%s' (not a resource file of this FMU?)", r->path,
                 r->line, magic, r->token);
        return 1;
    }
    if (expect_token(r, "the format version", err, n)) return 1;
    if (strcmp(r->token, "1") != 0) {
        snprintf(err, n, "%s: line %ld: format version %s, this FMU reads version 1", r->path, r->line, r->token);
        return 1;
    }
    return 0;
}

/* ------------------------------------------------------------------ the model arrays */
void uvms_arrays_free(uvms_arrays *a) {
    if (!a) return;
    for (size_t i = 0; i < a->count; i++) {
        free(a->arrays[i].name);
        free(a->arrays[i].doubles);
        free(a->arrays[i].ints);
    }
    free(a->arrays);
    free(a->kind);
    memset(a, 0, sizeof *a);
}

static int read_array(reader *r, uvms_array *arr, char *err, size_t n) {
    arr->is_int = strcmp(r->token, "int") == 0;
    if (!arr->is_int && strcmp(r->token, "double") != 0) {
        snprintf(err, n, "%s: line %ld: expected 'double', 'int' or 'end', found '%s'", r->path, r->line, r->token);
        return 1;
    }
    if (expect_token(r, "an array name", err, n)) return 1;
    arr->name = copy_string(r->token);
    char what[160];
    snprintf(what, sizeof what, "the size of %s", r->token);
    if (!arr->name || parse_size(r, what, &arr->count, err, n)) return 1;
    size_t bytes = arr->count ? arr->count : 1;
    if (arr->is_int) arr->ints = (long *)calloc(bytes, sizeof(long));
    else arr->doubles = (double *)calloc(bytes, sizeof(double));
    if (!arr->ints && !arr->doubles) {
        snprintf(err, n, "%s: out of memory for %s", r->path, arr->name);
        return 1;
    }
    for (size_t i = 0; i < arr->count; i++) {
        int got = next_token(r, err, n);
        if (got < 0) return 1;
        if (got == 0) {
            snprintf(err, n, "%s: line %ld: %s: the file ends after %zu of %zu numbers (truncated?)", r->path, r->line,
                     arr->name, i, arr->count);
            return 1;
        }
        int bad = arr->is_int ? parse_long(r->token, &arr->ints[i]) : parse_double(r->token, &arr->doubles[i]);
        if (bad) {
            snprintf(err, n, "%s: line %ld: %s[%zu]: '%s' is not %s", r->path, r->line, arr->name, i, r->token,
                     arr->is_int ? "an integer" : "a number (finite or inf)");
            return 1;
        }
    }
    return 0;
}

int uvms_arrays_read(uvms_arrays *out, const char *path, char *err, size_t n) {
    memset(out, 0, sizeof *out);
    reader r;
    if (open_reader(&r, path, err, n)) return 1;
    int bad = header(&r, "uvms-model", err, n) || expect_token(&r, "the FMU kind", err, n);
    if (!bad) bad = !(out->kind = copy_string(r.token));
    while (!bad) {
        int got = next_token(&r, err, n);
        if (got <= 0) {
            if (got == 0) snprintf(err, n, "%s: line %ld: the file ends without 'end' (truncated?)", path, r.line);
            bad = 1;
            break;
        }
        if (strcmp(r.token, "end") == 0) {
            if (next_token(&r, err, n) != 0) {
                snprintf(err, n, "%s: line %ld: text after 'end'", path, r.line);
                bad = 1;
            }
            break;
        }
        uvms_array *grown = (uvms_array *)realloc(out->arrays, (out->count + 1) * sizeof(uvms_array));
        if (!grown) {
            snprintf(err, n, "%s: out of memory", path);
            bad = 1;
            break;
        }
        out->arrays = grown;
        memset(&out->arrays[out->count], 0, sizeof(uvms_array));
        out->count++;
        bad = read_array(&r, &out->arrays[out->count - 1], err, n);
        for (size_t i = 0; i + 1 < out->count && !bad; i++) {
            if (strcmp(out->arrays[i].name, out->arrays[out->count - 1].name) == 0) {
                snprintf(err, n, "%s: line %ld: the array %s appears twice", path, r.line, out->arrays[i].name);
                bad = 1;
            }
        }
    }
    free(r.text);
    if (bad) uvms_arrays_free(out);
    return bad;
}

const uvms_array *uvms_array_get(const uvms_arrays *a, const char *name, int is_int, size_t count, char *err,
                                 size_t n) {
    for (size_t i = 0; i < a->count; i++) {
        const uvms_array *arr = &a->arrays[i];
        if (strcmp(arr->name, name) != 0) continue;
        if (arr->is_int != is_int) {
            snprintf(err, n, "uvms_model.txt: %s: expected an array of %s", name, is_int ? "int" : "double");
            return NULL;
        }
        if (count != (size_t)-1 && arr->count != count) {
            snprintf(err, n, "uvms_model.txt: %s: expected %zu values, found %zu", name, count, arr->count);
            return NULL;
        }
        return arr;
    }
    snprintf(err, n, "uvms_model.txt: the array %s is missing", name);
    return NULL;
}

/* ------------------------------------------------------------------ the variable table */
void uvms_variables_free(uvms_variables *v) {
    if (!v) return;
    for (size_t i = 0; i < v->count; i++) {
        free(v->rows[i].name);
        free(v->rows[i].signal);
        free(v->rows[i].start);
    }
    free(v->rows);
    free(v->token);
    memset(v, 0, sizeof *v);
}

static int read_row(reader *r, uvms_variable *row, size_t index, char *err, size_t n) {
    size_t vr;
    if (parse_size(r, "a value reference", &vr, err, n)) return 1;
    if (vr != index) {
        snprintf(err, n, "%s: line %ld: value reference %zu where %zu was expected (in order from 0)", r->path,
                 r->line, vr, index);
        return 1;
    }
    row->vr = (unsigned)vr;
    if (expect_token(r, "a causality", err, n)) return 1;
    row->causality = r->token[0];
    if (r->token[1] || !strchr("iopx", row->causality)) {
        snprintf(err, n, "%s: line %ld: causality '%s' (expected i, o, p or x)", r->path, r->line, r->token);
        return 1;
    }
    if (expect_token(r, "a variability", err, n)) return 1;
    row->variability = r->token[0];
    if (r->token[1] || !strchr("ftc", row->variability)) {
        snprintf(err, n, "%s: line %ld: variability '%s' (expected f, t or c)", r->path, r->line, r->token);
        return 1;
    }
    if (expect_token(r, "a signal name", err, n) || !(row->signal = copy_string(r->token))) return 1;
    if (parse_size(r, "the first element", &row->first, err, n) || parse_size(r, "the element count", &row->count, err, n))
        return 1;
    if (row->count == 0) {
        snprintf(err, n, "%s: line %ld: a variable of no elements", r->path, r->line);
        return 1;
    }
    if (expect_token(r, "a variable name", err, n) || !(row->name = copy_string(r->token))) return 1;
    if (expect_token(r, "start values or '-'", err, n)) return 1;
    if (strcmp(r->token, "-") == 0) return 0;
    row->start = (double *)calloc(row->count, sizeof(double));
    if (!row->start) return 1;
    for (size_t k = 0; k < row->count; k++) {
        if (k > 0 && expect_token(r, "a start value", err, n)) return 1;
        if (parse_double(r->token, &row->start[k]) || !isfinite(row->start[k])) {
            snprintf(err, n, "%s: line %ld: %s: start value '%s' is not a finite number", r->path, r->line, row->name,
                     r->token);
            return 1;
        }
    }
    return 0;
}

int uvms_variables_read(uvms_variables *out, const char *path, char *err, size_t n) {
    memset(out, 0, sizeof *out);
    reader r;
    if (open_reader(&r, path, err, n)) return 1;
    size_t count = 0;
    int bad = header(&r, "uvms-variables", err, n) || expect_token(&r, "the instantiation token", err, n);
    if (!bad) bad = !(out->token = copy_string(r.token)) || parse_size(&r, "the number of variables", &count, err, n);
    if (!bad) {
        out->rows = (uvms_variable *)calloc(count ? count : 1, sizeof(uvms_variable));
        bad = !out->rows;
    }
    for (size_t i = 0; i < count && !bad; i++) {
        out->count = i + 1;
        bad = read_row(&r, &out->rows[i], i, err, n);
    }
    if (!bad) {
        int got = next_token(&r, err, n);
        if (got <= 0 || strcmp(r.token, "end") != 0) {
            if (got >= 0) snprintf(err, n, "%s: line %ld: expected 'end' after %zu variables%s", path, r.line, count,
                                   got == 0 ? " (truncated?)" : "");
            bad = 1;
        } else if (next_token(&r, err, n) != 0) {
            snprintf(err, n, "%s: line %ld: text after 'end'", path, r.line);
            bad = 1;
        }
    }
    free(r.text);
    if (bad) uvms_variables_free(out);
    return bad;
}

/* ------------------------------------------------------------------ file: URIs */
static int hex(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

char *uvms_uri_to_path(const char *uri, char *err, size_t n) {
    if (!uri || !*uri) {
        snprintf(err, n, "no resource location given (fmuResourceLocation is %s)", uri ? "empty" : "NULL");
        return NULL;
    }
    const char *p = NULL;
    if (strncmp(uri, "file:///", 8) == 0) p = uri + 7;
    else if (strncmp(uri, "file://localhost/", 17) == 0) p = uri + 16;
    else if (strncmp(uri, "file:/", 6) == 0 && uri[6] != '/') p = uri + 5;
    if (!p) {
        snprintf(err, n, "resource location '%.200s' is not a local file: URI (file:///...)", uri);
        return NULL;
    }
#ifdef _WIN32
    if (p[0] == '/' && p[1] && p[2] == ':') p++; /* file:///C:/x -> C:/x */
#endif
    char *path = (char *)malloc(strlen(p) + 1);
    if (!path) return NULL;
    size_t k = 0;
    for (; *p; p++) {
        if (*p != '%') {
            path[k++] = *p;
            continue;
        }
        int hi = hex(p[1]), lo = hi < 0 ? -1 : hex(p[2]);
        if (hi < 0 || lo < 0 || (hi == 0 && lo == 0)) {
            snprintf(err, n, "resource location '%.200s': %s", uri,
                     hi == 0 && lo == 0 ? "%00 (a NUL byte) cannot be part of a path" : "a '%' not followed by two hex digits");
            free(path);
            return NULL;
        }
        path[k++] = (char)(hi * 16 + lo);
        p += 2;
    }
    path[k] = 0;
    return path;
}
