// cosmetic_oiio.cpp: extern "C" shim over the OpenImageIO 2.x C++ API.
//
// Every exported function body sits inside COSMETIC_TRY ... COSMETIC_CATCH, which
// expands to `try { ... } catch (const std::exception&) ... catch (...)`: an exception
// unwinding into Rust frames is undefined behaviour. OIIO reports most failures by
// return value plus an error string, kept in one of two places: OIIO::geterror() (global,
// per thread) when no ImageInput/ImageOutput could be made, the object's geterror()
// otherwise. `fail_global` / `fail_object` move that string into our thread-local slot.

#include "cosmetic_oiio.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <memory>
#include <string>
#include <vector>

using namespace OIIO;

struct cosmetic_oiio_input {
    std::unique_ptr<ImageInput> in;
    std::string path;
};

struct cosmetic_oiio_spec {
    ImageSpec spec;
};

namespace {

thread_local std::string t_error;
thread_local bool t_has_error = false;

void set_error(const std::string &message) noexcept {
    t_has_error = true;
    try {
        t_error = message.empty() ? std::string("OpenImageIO failed without a message") : message;
    } catch (...) {
        t_error.clear();
    }
}

void clear_error() noexcept {
    t_has_error = false;
    t_error.clear();
}

int invalid(const char *what) {
    set_error(what);
    return COSMETIC_OIIO_ERR_INVALID_ARGUMENT;
}

// A failure with no object: the message is in OIIO's global error slot.
int fail_global(int code, const std::string &context) {
    std::string msg = OIIO::geterror();
    set_error(msg.empty() ? context : msg);
    return code;
}

// A failure of an object: the message is in the object's own slot.
template <class T> int fail_object(const T &obj, int code, const std::string &context) {
    std::string msg = obj.geterror();
    if (msg.empty()) msg = OIIO::geterror();  // some plugins report globally
    // The Rust side prefixes the path and the stage, so OIIO's own text is enough.
    set_error(msg.empty() ? context : msg);
    return code;
}

int to_base(TypeDesc t) {
    switch (t.basetype) {
    case TypeDesc::UINT8: return COSMETIC_OIIO_BASE_UINT8;
    case TypeDesc::INT8: return COSMETIC_OIIO_BASE_INT8;
    case TypeDesc::UINT16: return COSMETIC_OIIO_BASE_UINT16;
    case TypeDesc::INT16: return COSMETIC_OIIO_BASE_INT16;
    case TypeDesc::UINT32: return COSMETIC_OIIO_BASE_UINT32;
    case TypeDesc::INT32: return COSMETIC_OIIO_BASE_INT32;
    case TypeDesc::UINT64: return COSMETIC_OIIO_BASE_UINT64;
    case TypeDesc::INT64: return COSMETIC_OIIO_BASE_INT64;
    case TypeDesc::HALF: return COSMETIC_OIIO_BASE_HALF;
    case TypeDesc::FLOAT: return COSMETIC_OIIO_BASE_FLOAT;
    case TypeDesc::DOUBLE: return COSMETIC_OIIO_BASE_DOUBLE;
    case TypeDesc::STRING: return COSMETIC_OIIO_BASE_STRING;
    case TypeDesc::PTR: return COSMETIC_OIIO_BASE_PTR;
    default: return COSMETIC_OIIO_BASE_UNKNOWN;
    }
}

bool from_base(int base, TypeDesc *out) {
    switch (base) {
    case COSMETIC_OIIO_BASE_UINT8: *out = TypeDesc::UINT8; return true;
    case COSMETIC_OIIO_BASE_INT8: *out = TypeDesc::INT8; return true;
    case COSMETIC_OIIO_BASE_UINT16: *out = TypeDesc::UINT16; return true;
    case COSMETIC_OIIO_BASE_INT16: *out = TypeDesc::INT16; return true;
    case COSMETIC_OIIO_BASE_UINT32: *out = TypeDesc::UINT32; return true;
    case COSMETIC_OIIO_BASE_INT32: *out = TypeDesc::INT32; return true;
    case COSMETIC_OIIO_BASE_HALF: *out = TypeDesc::HALF; return true;
    case COSMETIC_OIIO_BASE_FLOAT: *out = TypeDesc::FLOAT; return true;
    case COSMETIC_OIIO_BASE_DOUBLE: *out = TypeDesc::DOUBLE; return true;
    default: return false;
    }
}

// The in-memory sample types of pixel buffers crossing the shim: float or half.
bool sample_type(int base, TypeDesc *out) {
    if (base != COSMETIC_OIIO_BASE_FLOAT && base != COSMETIC_OIIO_BASE_HALF) return false;
    return from_base(base, out);
}

// Whether every channel is stored as `spec.format` (OIIO fills channelformats only when
// they differ, but a reader may list equal ones).
bool uniform_format(const ImageSpec &spec) {
    for (const TypeDesc &t : spec.channelformats)
        if (t != spec.format) return false;
    return true;
}

}  // namespace

#define COSMETIC_TRY \
    try {            \
        clear_error();
#define COSMETIC_CATCH                                       \
    }                                                        \
    catch (const std::exception &e) {                        \
        set_error(std::string("C++ exception: ") + e.what()); \
        return COSMETIC_OIIO_ERR_STD;                        \
    }                                                        \
    catch (...) {                                            \
        set_error("unknown C++ exception in OpenImageIO");   \
        return COSMETIC_OIIO_ERR_UNKNOWN;                    \
    }

extern "C" {

const char *cosmetic_oiio_last_error(void) {
    try {
        return t_has_error ? t_error.c_str() : nullptr;
    } catch (...) {
        return nullptr;
    }
}

void cosmetic_oiio_clear_error(void) {
    try {
        clear_error();
    } catch (...) {
    }
}

int cosmetic_oiio_version(const char **header_version, int *library_version) {
    COSMETIC_TRY
    if (!header_version || !library_version) return invalid("null out pointer");
    *header_version = OIIO_VERSION_STRING;
    *library_version = OIIO::openimageio_version();
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_input_open(const char *path, cosmetic_oiio_input **out) {
    COSMETIC_TRY
    if (!path || !out) return invalid("null argument");
    *out = nullptr;
    OIIO::geterror();  // drop any stale global message of this thread
    auto in = ImageInput::open(path);
    if (!in) return fail_global(COSMETIC_OIIO_ERR_OPEN, std::string("cannot open ") + path);
    *out = new cosmetic_oiio_input{std::move(in), path};
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_input_free(cosmetic_oiio_input *input) {
    COSMETIC_TRY
    if (input && input->in) {
        input->in->close();
        input->in->geterror();  // a close error has nowhere to go; do not leave it pending
    }
    delete input;
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_input_format_name(const cosmetic_oiio_input *input, const char **out) {
    COSMETIC_TRY
    if (!input || !out) return invalid("null argument");
    *out = input->in->format_name();
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_input_subimage_spec(cosmetic_oiio_input *input, int subimage,
                                      cosmetic_oiio_spec **out) {
    COSMETIC_TRY
    if (!input || !out) return invalid("null argument");
    *out = nullptr;
    if (subimage < 0) return invalid("negative subimage");
    if (!input->in->seek_subimage(subimage, 0)) {
        input->in->geterror();  // "no such subimage" is an answer, not an error
        return COSMETIC_OIIO_OK;
    }
    *out = new cosmetic_oiio_spec{input->in->spec()};
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_input_read(cosmetic_oiio_input *input, int subimage, int basetype,
                             void *data, size_t nvalues) {
    COSMETIC_TRY
    if (!input || !data) return invalid("null argument");
    TypeDesc type;
    if (!sample_type(basetype, &type)) return invalid("read as float or half only");
    ImageInput &in = *input->in;
    if (!in.seek_subimage(subimage, 0))
        return fail_object(in, COSMETIC_OIIO_ERR_OIIO,
                           "no subimage " + std::to_string(subimage) + " in " + input->path);
    const ImageSpec &spec = in.spec();
    if (spec.deep) {
        set_error(input->path + ": deep images are not supported");
        return COSMETIC_OIIO_ERR_UNSUPPORTED;
    }
    if (spec.depth > 1) {
        set_error(input->path + ": volume images are not supported");
        return COSMETIC_OIIO_ERR_UNSUPPORTED;
    }
    size_t want = size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels);
    if (nvalues != want) return invalid("pixel buffer size does not match the data window");
    // Half out only from half in: OIIO would round other channels to half silently.
    if (type == TypeDesc::HALF && !(uniform_format(spec) && spec.format == TypeDesc::HALF))
        return invalid("read as half only when every channel is stored as half");
    bool ok = in.read_image(subimage, 0, 0, spec.nchannels, type, data);
    // A reader may return true yet record an error (e.g. a scanline it could not
    // decode): treat both as failure so damaged files never pass as good.
    if (!ok || in.has_error())
        return fail_object(in, COSMETIC_OIIO_ERR_OIIO, "cannot read " + input->path);
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_spec_new(int width, int height, int nchannels, cosmetic_oiio_spec **out) {
    COSMETIC_TRY
    if (!out) return invalid("null argument");
    *out = nullptr;
    if (width <= 0 || height <= 0 || nchannels <= 0) return invalid("non-positive size");
    *out = new cosmetic_oiio_spec{ImageSpec(width, height, nchannels, TypeDesc::FLOAT)};
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_spec_free(cosmetic_oiio_spec *spec) {
    COSMETIC_TRY
    delete spec;
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_spec_dims(const cosmetic_oiio_spec *spec, cosmetic_oiio_dims *out) {
    COSMETIC_TRY
    if (!spec || !out) return invalid("null argument");
    const ImageSpec &s = spec->spec;
    out->x = s.x;
    out->y = s.y;
    out->width = s.width;
    out->height = s.height;
    out->full_x = s.full_x;
    out->full_y = s.full_y;
    out->full_width = s.full_width;
    out->full_height = s.full_height;
    out->depth = s.depth;
    out->nchannels = s.nchannels;
    out->format = to_base(s.channelformats.empty() ? s.format : s.channelformats[0]);
    out->deep = s.deep ? 1 : 0;
    out->tile_width = s.tile_width;
    out->tile_height = s.tile_height;
    out->alpha_channel = s.alpha_channel;
    out->uniform_format = uniform_format(s) ? 1 : 0;
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_spec_set_windows(cosmetic_oiio_spec *spec, int x, int y, int full_x,
                                   int full_y, int full_width, int full_height) {
    COSMETIC_TRY
    if (!spec) return invalid("null argument");
    if (full_width <= 0 || full_height <= 0) return invalid("empty display window");
    ImageSpec &s = spec->spec;
    s.x = x;
    s.y = y;
    s.full_x = full_x;
    s.full_y = full_y;
    s.full_width = full_width;
    s.full_height = full_height;
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_spec_set_format(cosmetic_oiio_spec *spec, int basetype) {
    COSMETIC_TRY
    if (!spec) return invalid("null argument");
    TypeDesc t;
    if (!from_base(basetype, &t)) return invalid("unsupported pixel format");
    spec->spec.set_format(t);
    spec->spec.channelformats.clear();
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_spec_channel_name(const cosmetic_oiio_spec *spec, int index,
                                    const char **out) {
    COSMETIC_TRY
    if (!spec || !out) return invalid("null argument");
    if (index < 0 || size_t(index) >= spec->spec.channelnames.size())
        return invalid("channel index out of range");
    *out = spec->spec.channelnames[size_t(index)].c_str();
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_spec_set_channel_name(cosmetic_oiio_spec *spec, int index, const char *name) {
    COSMETIC_TRY
    if (!spec || !name) return invalid("null argument");
    ImageSpec &s = spec->spec;
    if (index < 0 || index >= s.nchannels) return invalid("channel index out of range");
    s.channelnames.resize(size_t(s.nchannels));
    s.channelnames[size_t(index)] = name;
    std::string n(name);
    if (n == "A" || n == "a" || (n.size() > 2 && n.compare(n.size() - 2, 2, ".A") == 0)) {
        if (s.alpha_channel < 0) s.alpha_channel = index;
    } else if (s.alpha_channel == index) {
        s.alpha_channel = -1;
    }
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_spec_num_attrs(const cosmetic_oiio_spec *spec, int *out) {
    COSMETIC_TRY
    if (!spec || !out) return invalid("null argument");
    *out = int(spec->spec.extra_attribs.size());
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_spec_attr(const cosmetic_oiio_spec *spec, int index, cosmetic_oiio_attr *out) {
    COSMETIC_TRY
    if (!spec || !out) return invalid("null argument");
    if (index < 0 || size_t(index) >= spec->spec.extra_attribs.size())
        return invalid("attribute index out of range");
    const ParamValue &p = spec->spec.extra_attribs[size_t(index)];
    TypeDesc t = p.type();
    out->name = p.name().c_str();  // ustring: interned, lives forever
    out->type_name = t.c_str();    // interned too
    out->basetype = to_base(t);
    out->count = int32_t(t.numelements() * t.aggregate * size_t(p.nvalues()));
    // For STRING, ParamValue stores ustrings, each exactly one `const char *`.
    static_assert(sizeof(ustring) == sizeof(const char *), "ustring is one pointer");
    out->data = p.data();
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_spec_set_attr(cosmetic_oiio_spec *spec, const char *name,
                                const char *type_name, const void *data) {
    COSMETIC_TRY
    if (!spec || !name || !type_name || !data) return invalid("null argument");
    TypeDesc t(type_name);
    if (t.basetype == TypeDesc::UNKNOWN || t.basetype == TypeDesc::NONE)
        return invalid("unknown attribute type name");
    // For STRING, ImageSpec::attribute copies each `const char *` into a ustring.
    spec->spec.attribute(name, t, data);
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_type_info(const char *type_name, int *basetype, int *count) {
    COSMETIC_TRY
    if (!type_name || !basetype || !count) return invalid("null argument");
    TypeDesc t(type_name);
    if (t.basetype == TypeDesc::UNKNOWN || t.basetype == TypeDesc::NONE)
        return invalid("unknown attribute type name");
    *basetype = to_base(t);
    *count = int(t.numelements() * t.aggregate);
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_spec_erase_attr(cosmetic_oiio_spec *spec, const char *name) {
    COSMETIC_TRY
    if (!spec || !name) return invalid("null argument");
    spec->spec.erase_attribute(name);
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

int cosmetic_oiio_write(const char *path, const char *format_name,
                        const cosmetic_oiio_spec *const *specs, int basetype,
                        const void *const *data, int n) {
    COSMETIC_TRY
    if (!path || !specs || !data || n <= 0) return invalid("null or empty argument");
    TypeDesc type;
    if (!sample_type(basetype, &type)) return invalid("write from float or half only");
    std::vector<ImageSpec> all;
    all.reserve(size_t(n));
    for (int i = 0; i < n; ++i) {
        if (!specs[i] || !data[i]) return invalid("null subimage");
        all.push_back(specs[i]->spec);
    }
    OIIO::geterror();  // drop any stale global message of this thread
    auto out = ImageOutput::create(format_name ? format_name : path);
    if (!out)
        return fail_global(COSMETIC_OIIO_ERR_OPEN, std::string("no writer for ") + path);
    if (n > 1 && !out->supports("multiimage")) {
        set_error(std::string(out->format_name()) + " cannot hold several subimages: " + path);
        return COSMETIC_OIIO_ERR_UNSUPPORTED;
    }
    bool opened = out->open(path, n, all.data());
    if (!opened) return fail_object(*out, COSMETIC_OIIO_ERR_OPEN, std::string("cannot create ") + path);
    // From here on a failure leaves a partial file: remove it.
    auto fail = [&](const std::string &what) {
        int code = fail_object(*out, COSMETIC_OIIO_ERR_OIIO, what);
        out->close();
        out->geterror();
        std::string ignored;
        Filesystem::remove(path, ignored);
        return code;
    };
    for (int i = 0; i < n; ++i) {
        if (i > 0 && !out->open(path, all[size_t(i)], ImageOutput::AppendSubimage))
            return fail(std::string("cannot append subimage ") + std::to_string(i) + " to " + path);
        if (!out->write_image(type, data[i]))
            return fail(std::string("cannot write ") + path);
    }
    if (!out->close()) return fail(std::string("cannot finish ") + path);
    return COSMETIC_OIIO_OK;
    COSMETIC_CATCH
}

}  // extern "C"
