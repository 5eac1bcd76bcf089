/* The C-variadic members of the OpenFX parameter and message suites, for the
 * cosmetic-ofx host-loader harness (plugin/tests/harness). Each reads its variable
 * arguments with <stdarg.h> as ofxParam.h / ofxMessage.h define them and hands them,
 * fixed-arity, to callbacks the Rust harness registers:
 *   paramGetValue(h, ...)             -> get(h, 0, 0.0, outs, n)
 *   paramGetValueAtTime(h, t, ...)    -> get(h, 1, t, outs, n)
 *   message / setPersistentMessage    -> message(h, type, id, vsnprintf(format, ...), persistent)
 * where n, the number of pointer arguments, comes from the harness (arity(h): 1 for
 * double/int/bool/string/choice, 2 for 2D, 3 for 3D and RGB, 4 for RGBA). */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef int OfxStatus;
typedef void *OfxParamHandle;

#define OFX_STAT_FAILED 1
#define OFX_STAT_ERR_BAD_HANDLE 9
#define OFX_STAT_ERR_MEMORY 8
#define MAX_OUTS 4

typedef int (*arity_fn)(OfxParamHandle);
typedef OfxStatus (*get_fn)(OfxParamHandle, int has_time, double time, void **outs, int n);
typedef OfxStatus (*message_fn)(void *handle, const char *type, const char *id, const char *text,
                                int persistent);

static arity_fn g_arity;
static get_fn g_get;
static message_fn g_message;

void ofxshim_register(arity_fn arity, get_fn get, message_fn message) {
    g_arity = arity;
    g_get = get;
    g_message = message;
}

static OfxStatus get_va(OfxParamHandle h, int has_time, double t, va_list ap) {
    void *outs[MAX_OUTS];
    int n, i;
    if (!g_arity || !g_get)
        return OFX_STAT_FAILED;
    n = g_arity(h);
    if (n < 1 || n > MAX_OUTS)
        return OFX_STAT_ERR_BAD_HANDLE;
    for (i = 0; i < n; i++)
        outs[i] = va_arg(ap, void *);
    return g_get(h, has_time, t, outs, n);
}

OfxStatus ofxshim_paramGetValue(OfxParamHandle h, ...) {
    va_list ap;
    OfxStatus st;
    va_start(ap, h);
    st = get_va(h, 0, 0.0, ap);
    va_end(ap);
    return st;
}

OfxStatus ofxshim_paramGetValueAtTime(OfxParamHandle h, double t, ...) {
    va_list ap;
    OfxStatus st;
    va_start(ap, t);
    st = get_va(h, 1, t, ap);
    va_end(ap);
    return st;
}

static OfxStatus message_va(void *handle, const char *type, const char *id, const char *format,
                            int persistent, va_list ap) {
    va_list copy;
    int len;
    char *text;
    OfxStatus st;
    if (!g_message)
        return OFX_STAT_FAILED;
    if (!format)
        return g_message(handle, type, id, "", persistent);
    va_copy(copy, ap);
    len = vsnprintf(NULL, 0, format, copy);
    va_end(copy);
    if (len < 0)
        return OFX_STAT_FAILED;
    text = malloc((size_t)len + 1);
    if (!text)
        return OFX_STAT_ERR_MEMORY;
    vsnprintf(text, (size_t)len + 1, format, ap);
    st = g_message(handle, type, id, text, persistent);
    free(text);
    return st;
}

OfxStatus ofxshim_message(void *handle, const char *type, const char *id, const char *format, ...) {
    va_list ap;
    OfxStatus st;
    va_start(ap, format);
    st = message_va(handle, type, id, format, 0, ap);
    va_end(ap);
    return st;
}

OfxStatus ofxshim_setPersistentMessage(void *handle, const char *type, const char *id,
                                       const char *format, ...) {
    va_list ap;
    OfxStatus st;
    va_start(ap, format);
    st = message_va(handle, type, id, format, 1, ap);
    va_end(ap);
    return st;
}
