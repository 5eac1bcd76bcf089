// cosmetic_ocio.cpp: extern "C" shim over the OpenColorIO 2.x C++ API.
//
// Every exported function body sits inside COSMETIC_TRY ... COSMETIC_CATCH, which
// expands to `try { ... } catch (const OCIO::ExceptionMissingFile&) ... catch (const
// std::exception&) ... catch (...)`: OCIO throws from almost any Config call, and an
// exception unwinding into Rust frames is undefined behaviour. The message goes to a
// thread-local string read by cosmetic_ocio_last_error().

#include "cosmetic_ocio.h"

#include <OpenColorIO/OpenColorIO.h>

#include <sstream>
#include <string>

namespace OCIO = OCIO_NAMESPACE;

struct cosmetic_ocio_config {
    OCIO::ConstConfigRcPtr config;
};

struct cosmetic_ocio_processor {
    OCIO::ConstProcessorRcPtr processor;
};

struct cosmetic_ocio_cpu_processor {
    OCIO::ConstCPUProcessorRcPtr cpu;
};

namespace {

thread_local std::string t_error;
thread_local bool t_has_error = false;

// Never throws: a failure to copy the message (out of memory) keeps a fixed text.
void set_error(const char *message) noexcept {
    t_has_error = true;
    try {
        t_error.assign(message ? message : "(no message)");
    } catch (...) {
        t_error.clear();  // clear() on std::string does not throw
    }
}

void clear_error() noexcept {
    t_has_error = false;
    t_error.clear();
}

int invalid(const char *what) noexcept {
    set_error(what);
    return COSMETIC_OCIO_ERR_INVALID_ARGUMENT;
}

OCIO::OptimizationFlags to_flags(int level, bool *ok) noexcept {
    *ok = true;
    switch (level) {
    case COSMETIC_OCIO_OPT_NONE: return OCIO::OPTIMIZATION_NONE;
    case COSMETIC_OCIO_OPT_LOSSLESS: return OCIO::OPTIMIZATION_LOSSLESS;
    case COSMETIC_OCIO_OPT_DEFAULT: return OCIO::OPTIMIZATION_DEFAULT;
    case COSMETIC_OCIO_OPT_GOOD: return OCIO::OPTIMIZATION_GOOD;
    case COSMETIC_OCIO_OPT_DRAFT: return OCIO::OPTIMIZATION_DRAFT;
    default: *ok = false; return OCIO::OPTIMIZATION_NONE;
    }
}

}  // namespace

#define COSMETIC_TRY \
    try {            \
        clear_error();
#define COSMETIC_CATCH                               \
    }                                                \
    catch (const OCIO::ExceptionMissingFile &e) {    \
        set_error(e.what());                         \
        return COSMETIC_OCIO_ERR_MISSING_FILE;       \
    }                                                \
    catch (const OCIO::Exception &e) {               \
        set_error(e.what());                         \
        return COSMETIC_OCIO_ERR_OCIO;               \
    }                                                \
    catch (const std::exception &e) {                \
        set_error(e.what());                         \
        return COSMETIC_OCIO_ERR_STD;                \
    }                                                \
    catch (...) {                                    \
        set_error("unknown C++ exception in OpenColorIO"); \
        return COSMETIC_OCIO_ERR_UNKNOWN;            \
    }

extern "C" {

const char *cosmetic_ocio_last_error(void) {
    try {
        return t_has_error ? t_error.c_str() : nullptr;
    } catch (...) {
        return nullptr;
    }
}

void cosmetic_ocio_clear_error(void) {
    try {
        clear_error();
    } catch (...) {
    }
}

int cosmetic_ocio_version(const char **out) {
    COSMETIC_TRY
    if (!out) return invalid("null out pointer");
    *out = OCIO::GetVersion();
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

static int wrap_config(OCIO::ConstConfigRcPtr config, cosmetic_ocio_config **out) {
    if (!config) {
        set_error("OpenColorIO returned no config");
        return COSMETIC_OCIO_ERR_OCIO;
    }
    *out = new cosmetic_ocio_config{std::move(config)};
    return COSMETIC_OCIO_OK;
}

int cosmetic_ocio_config_from_file(const char *path, cosmetic_ocio_config **out) {
    COSMETIC_TRY
    if (!path || !out) return invalid("null argument");
    *out = nullptr;
    return wrap_config(OCIO::Config::CreateFromFile(path), out);
    COSMETIC_CATCH
}

int cosmetic_ocio_config_from_string(const char *yaml, cosmetic_ocio_config **out) {
    COSMETIC_TRY
    if (!yaml || !out) return invalid("null argument");
    *out = nullptr;
    std::istringstream stream{std::string(yaml)};
    return wrap_config(OCIO::Config::CreateFromStream(stream), out);
    COSMETIC_CATCH
}

int cosmetic_ocio_config_from_env(cosmetic_ocio_config **out) {
    COSMETIC_TRY
    if (!out) return invalid("null argument");
    *out = nullptr;
    return wrap_config(OCIO::Config::CreateFromEnv(), out);
    COSMETIC_CATCH
}

int cosmetic_ocio_config_free(cosmetic_ocio_config *config) {
    COSMETIC_TRY
    delete config;
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

int cosmetic_ocio_config_validate(const cosmetic_ocio_config *config) {
    COSMETIC_TRY
    if (!config) return invalid("null config");
    config->config->validate();
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

int cosmetic_ocio_config_name(const cosmetic_ocio_config *config, const char **out) {
    COSMETIC_TRY
    if (!config || !out) return invalid("null argument");
    const char *name = config->config->getName();
    *out = name ? name : "";
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

int cosmetic_ocio_config_num_colorspaces(const cosmetic_ocio_config *config, int *out) {
    COSMETIC_TRY
    if (!config || !out) return invalid("null argument");
    *out = config->config->getNumColorSpaces();
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

int cosmetic_ocio_config_colorspace_name(const cosmetic_ocio_config *config, int index,
                                         const char **out) {
    COSMETIC_TRY
    if (!config || !out) return invalid("null argument");
    if (index < 0 || index >= config->config->getNumColorSpaces())
        return invalid("colour space index out of range");
    *out = config->config->getColorSpaceNameByIndex(index);
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

int cosmetic_ocio_config_num_roles(const cosmetic_ocio_config *config, int *out) {
    COSMETIC_TRY
    if (!config || !out) return invalid("null argument");
    *out = config->config->getNumRoles();
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

int cosmetic_ocio_config_role(const cosmetic_ocio_config *config, int index, const char **role,
                              const char **colorspace) {
    COSMETIC_TRY
    if (!config || !role || !colorspace) return invalid("null argument");
    if (index < 0 || index >= config->config->getNumRoles())
        return invalid("role index out of range");
    *role = config->config->getRoleName(index);
    *colorspace = config->config->getRoleColorSpace(index);
    if (!*role) *role = "";
    if (!*colorspace) *colorspace = "";
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

int cosmetic_ocio_config_resolve(const cosmetic_ocio_config *config, const char *name,
                                 const char **canonical, int *is_data) {
    COSMETIC_TRY
    if (!config || !name || !canonical || !is_data) return invalid("null argument");
    OCIO::ConstColorSpaceRcPtr cs = config->config->getColorSpace(name);
    if (!cs) {
        std::string msg = "colour space or role '";
        msg += name;
        msg += "' is not in the config";
        set_error(msg.c_str());
        return COSMETIC_OCIO_ERR_NOT_FOUND;
    }
    // The ColorSpace object is owned by the config, so its name outlives this call.
    *canonical = cs->getName();
    *is_data = cs->isData() ? 1 : 0;
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

int cosmetic_ocio_processor_create(const cosmetic_ocio_config *config, const char *src,
                                   const char *dst, cosmetic_ocio_processor **out) {
    COSMETIC_TRY
    if (!config || !src || !dst || !out) return invalid("null argument");
    *out = nullptr;
    // Resolve first so an unknown name is reported as NOT_FOUND, not as a generic
    // OCIO exception.
    for (const char *name : {src, dst}) {
        if (!config->config->getColorSpace(name)) {
            std::string msg = "colour space or role '";
            msg += name;
            msg += "' is not in the config";
            set_error(msg.c_str());
            return COSMETIC_OCIO_ERR_NOT_FOUND;
        }
    }
    OCIO::ConstProcessorRcPtr processor = config->config->getProcessor(src, dst);
    if (!processor) {
        set_error("OpenColorIO returned no processor");
        return COSMETIC_OCIO_ERR_OCIO;
    }
    *out = new cosmetic_ocio_processor{std::move(processor)};
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

int cosmetic_ocio_processor_free(cosmetic_ocio_processor *processor) {
    COSMETIC_TRY
    delete processor;
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

int cosmetic_ocio_processor_cpu(const cosmetic_ocio_processor *processor, int level,
                                cosmetic_ocio_cpu_processor **out) {
    COSMETIC_TRY
    if (!processor || !out) return invalid("null argument");
    *out = nullptr;
    bool ok = false;
    OCIO::OptimizationFlags flags = to_flags(level, &ok);
    if (!ok) return invalid("unknown optimisation level");
    OCIO::ConstCPUProcessorRcPtr cpu = processor->processor->getOptimizedCPUProcessor(
        OCIO::BIT_DEPTH_F32, OCIO::BIT_DEPTH_F32, flags);
    if (!cpu) {
        set_error("OpenColorIO returned no CPU processor");
        return COSMETIC_OCIO_ERR_OCIO;
    }
    *out = new cosmetic_ocio_cpu_processor{std::move(cpu)};
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

int cosmetic_ocio_cpu_free(cosmetic_ocio_cpu_processor *cpu) {
    COSMETIC_TRY
    delete cpu;
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

int cosmetic_ocio_cpu_is_noop(const cosmetic_ocio_cpu_processor *cpu, int *out) {
    COSMETIC_TRY
    if (!cpu || !out) return invalid("null argument");
    *out = cpu->cpu->isNoOp() ? 1 : 0;
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

int cosmetic_ocio_cpu_cache_id(const cosmetic_ocio_cpu_processor *cpu, const char **out) {
    COSMETIC_TRY
    if (!cpu || !out) return invalid("null argument");
    *out = cpu->cpu->getCacheID();
    return COSMETIC_OCIO_OK;
    COSMETIC_CATCH
}

// Pixels per OCIO scanline. OCIO's CPU processor copies each scanline into an RGBA
// float buffer of its width and runs every op over that buffer in turn, so a line that
// fits in L1 beside its source (512 px: 8 KiB RGBA + 6 KiB RGB) keeps those passes in
// cache; one 16 Ki-pixel line (256 KiB) ran 1.1x the instructions and up to 1.5x the
// time (ocio/README.md "Speed").
static const size_t kLine = 512;

static int apply_packed(const cosmetic_ocio_cpu_processor *cpu, float *data, size_t npixels,
                        long channels) {
    if (!cpu) return invalid("null CPU processor");
    if (npixels == 0) return COSMETIC_OCIO_OK;
    if (!data) return invalid("null pixel buffer");
    // Whole lines of kLine pixels as one image (PackedImageDesc takes `long` sizes:
    // at most 1 << 20 lines per call), then the remainder as one short line.
    const size_t max_lines = size_t(1) << 20;
    size_t lines = npixels / kLine, start = 0;
    while (lines > 0) {
        size_t n = lines < max_lines ? lines : max_lines;
        OCIO::PackedImageDesc desc(data + start * size_t(channels), long(kLine), long(n), channels);
        cpu->cpu->apply(desc);
        start += n * kLine;
        lines -= n;
    }
    if (start < npixels) {
        OCIO::PackedImageDesc desc(data + start * size_t(channels), long(npixels - start), 1L,
                                   channels);
        cpu->cpu->apply(desc);
    }
    return COSMETIC_OCIO_OK;
}

int cosmetic_ocio_cpu_apply_rgb(const cosmetic_ocio_cpu_processor *cpu, float *data,
                                size_t npixels) {
    COSMETIC_TRY
    return apply_packed(cpu, data, npixels, 3);
    COSMETIC_CATCH
}

int cosmetic_ocio_cpu_apply_rgba(const cosmetic_ocio_cpu_processor *cpu, float *data,
                                 size_t npixels) {
    COSMETIC_TRY
    return apply_packed(cpu, data, npixels, 4);
    COSMETIC_CATCH
}

}  // extern "C"
