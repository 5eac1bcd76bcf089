/*
 * cosmetic_oiio.h: the C ABI of the OpenImageIO shim of `cosmetic-oiio`.
 *
 * This header is the ONLY input to bindgen (allowlisted by the prefixes
 * `cosmetic_oiio_` / `COSMETIC_OIIO_`); it includes no OIIO header, so the Rust
 * bindings do not depend on OIIO's C++ ABI.
 *
 * Contract of every function:
 *   - returns COSMETIC_OIIO_OK (0) or one of the COSMETIC_OIIO_ERR_* codes;
 *   - never lets a C++ exception escape (each body is inside try/catch);
 *   - on failure, stores a message in a thread-local buffer that
 *     cosmetic_oiio_last_error() returns and cosmetic_oiio_clear_error() empties.
 *     OIIO keeps errors in two places, and the shim collects both: the global
 *     OIIO::geterror() for failures to open or create a file (no object exists yet),
 *     the object's own geterror() for everything after;
 *   - `const char *` and `const void *` results point into the object passed in and
 *     stay valid while it lives and is not modified (callers copy them at once).
 *
 * Regenerate the Rust side (src/sys.rs) after editing: scripts/regen-bindings.sh.
 */
#ifndef COSMETIC_OIIO_H
#define COSMETIC_OIIO_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Status codes. */
#define COSMETIC_OIIO_OK 0
/* OIIO reported a failure (its message is in cosmetic_oiio_last_error()). */
#define COSMETIC_OIIO_ERR_OIIO 1
/* The file could not be opened or no reader/writer exists for it. */
#define COSMETIC_OIIO_ERR_OPEN 2
/* The file is of a kind this shim does not handle (deep, volumetric). */
#define COSMETIC_OIIO_ERR_UNSUPPORTED 3
/* A null pointer, a wrong buffer size, an unknown type name. */
#define COSMETIC_OIIO_ERR_INVALID_ARGUMENT 4
/* A std::exception. */
#define COSMETIC_OIIO_ERR_STD 5
/* Something thrown that is not a std::exception. */
#define COSMETIC_OIIO_ERR_UNKNOWN 6

/* Base types of pixel formats and attribute values (mapped from OIIO::TypeDesc). */
#define COSMETIC_OIIO_BASE_UNKNOWN 0
#define COSMETIC_OIIO_BASE_UINT8 1
#define COSMETIC_OIIO_BASE_INT8 2
#define COSMETIC_OIIO_BASE_UINT16 3
#define COSMETIC_OIIO_BASE_INT16 4
#define COSMETIC_OIIO_BASE_UINT32 5
#define COSMETIC_OIIO_BASE_INT32 6
#define COSMETIC_OIIO_BASE_UINT64 7
#define COSMETIC_OIIO_BASE_INT64 8
#define COSMETIC_OIIO_BASE_HALF 9
#define COSMETIC_OIIO_BASE_FLOAT 10
#define COSMETIC_OIIO_BASE_DOUBLE 11
#define COSMETIC_OIIO_BASE_STRING 12
#define COSMETIC_OIIO_BASE_PTR 13

/* An open image file (holds a std::unique_ptr<OIIO::ImageInput>). */
typedef struct cosmetic_oiio_input cosmetic_oiio_input;
/* An image description (holds an OIIO::ImageSpec). */
typedef struct cosmetic_oiio_spec cosmetic_oiio_spec;

/* The geometry and format of a spec. */
typedef struct cosmetic_oiio_dims {
    /* data window */
    int32_t x, y, width, height;
    /* display window ("full" in OIIO) */
    int32_t full_x, full_y, full_width, full_height;
    /* > 1 for volumes */
    int32_t depth;
    int32_t nchannels;
    /* COSMETIC_OIIO_BASE_* of the (first channel's) pixel format */
    int32_t format;
    /* 1 for deep images */
    int32_t deep;
    /* 0 for scanline images */
    int32_t tile_width, tile_height;
    /* index of the alpha channel or -1 */
    int32_t alpha_channel;
    /* 1 when every channel is stored as `format`, 0 when channels differ (channelformats) */
    int32_t uniform_format;
} cosmetic_oiio_dims;

/* One metadata attribute of a spec, borrowed from it. */
typedef struct cosmetic_oiio_attr {
    const char *name;
    /* OIIO's type name: "int", "float", "string", "matrix", "float[8]", "timecode"... */
    const char *type_name;
    /* COSMETIC_OIIO_BASE_* of each scalar */
    int32_t basetype;
    /* number of scalars in `data` (aggregate x array length x values) */
    int32_t count;
    /* `count` scalars of `basetype`; for STRING, `count` pointers to C strings */
    const void *data;
} cosmetic_oiio_attr;

/* Error of the last failed call on this thread, or NULL; valid until the next
 * shim call on this thread. */
const char *cosmetic_oiio_last_error(void);
void cosmetic_oiio_clear_error(void);

/* OIIO's version: the header's string (static) and the library's number (e.g. 20407). */
int cosmetic_oiio_version(const char **header_version, int *library_version);

/* Opens an image file for reading (OIIO::ImageInput::open). */
int cosmetic_oiio_input_open(const char *path, cosmetic_oiio_input **out);
/* Closes and frees; NULL is allowed. */
int cosmetic_oiio_input_free(cosmetic_oiio_input *input);
/* The reader's format name, e.g. "openexr", "png", "tiff". */
int cosmetic_oiio_input_format_name(const cosmetic_oiio_input *input, const char **out);
/* A copy of the spec of `subimage` (MIP level 0) in *out, or *out = NULL when the file
 * has no such subimage (not an error). */
int cosmetic_oiio_input_subimage_spec(cosmetic_oiio_input *input, int subimage,
                                      cosmetic_oiio_spec **out);
/* Reads all channels of `subimage` (MIP level 0) as interleaved samples of `basetype`
 * (COSMETIC_OIIO_BASE_FLOAT: 4-byte floats; COSMETIC_OIIO_BASE_HALF: 2-byte IEEE halves,
 * refused unless every channel is stored as half, so it never rounds): `nvalues` must be
 * width * height * nchannels of its data window. On success all `nvalues` are written. */
int cosmetic_oiio_input_read(cosmetic_oiio_input *input, int subimage, int basetype,
                             void *data, size_t nvalues);

/* A new float spec with a data window of width x height at (0, 0), display window the
 * same, channels named R, G, B, A, then channelN. */
int cosmetic_oiio_spec_new(int width, int height, int nchannels, cosmetic_oiio_spec **out);
int cosmetic_oiio_spec_free(cosmetic_oiio_spec *spec);
int cosmetic_oiio_spec_dims(const cosmetic_oiio_spec *spec, cosmetic_oiio_dims *out);
/* Data window origin and the display window. */
int cosmetic_oiio_spec_set_windows(cosmetic_oiio_spec *spec, int x, int y, int full_x,
                                   int full_y, int full_width, int full_height);
/* Pixel format for writing: COSMETIC_OIIO_BASE_HALF or _FLOAT (others: any OIIO knows). */
int cosmetic_oiio_spec_set_format(cosmetic_oiio_spec *spec, int basetype);
int cosmetic_oiio_spec_channel_name(const cosmetic_oiio_spec *spec, int index,
                                    const char **out);
int cosmetic_oiio_spec_set_channel_name(cosmetic_oiio_spec *spec, int index, const char *name);
int cosmetic_oiio_spec_num_attrs(const cosmetic_oiio_spec *spec, int *out);
int cosmetic_oiio_spec_attr(const cosmetic_oiio_spec *spec, int index, cosmetic_oiio_attr *out);
/* Sets (replaces) an attribute: `type_name` is parsed by OIIO::TypeDesc ("int", "float",
 * "string", "matrix", "float[8]", ...); `data` holds its scalars (for strings, an array of
 * `const char *`). */
int cosmetic_oiio_spec_set_attr(cosmetic_oiio_spec *spec, const char *name,
                                const char *type_name, const void *data);
/* How OIIO parses a type name: the base type and the number of scalars (e.g. "matrix":
 * FLOAT, 16; "string[3]": STRING, 3); COSMETIC_OIIO_ERR_INVALID_ARGUMENT if unknown. */
int cosmetic_oiio_type_info(const char *type_name, int *basetype, int *count);
int cosmetic_oiio_spec_erase_attr(cosmetic_oiio_spec *spec, const char *name);

/* Writes `n` subimages (n > 1 needs a multi-image format, e.g. multi-part EXR) of
 * interleaved pixels to `path`. `format_name` (e.g. "openexr") picks the writer;
 * NULL picks it from the file extension. data[i] holds width*height*nchannels samples of
 * specs[i], each of `basetype` (COSMETIC_OIIO_BASE_FLOAT or _HALF); the file's pixel type
 * is each spec's format (no conversion when the two agree). */
int cosmetic_oiio_write(const char *path, const char *format_name,
                        const cosmetic_oiio_spec *const *specs, int basetype,
                        const void *const *data, int n);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* COSMETIC_OIIO_H */
