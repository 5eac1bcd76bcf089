/*
 * cosmetic_ocio.h: the C ABI of the OpenColorIO shim of `cosmetic-ocio`.
 *
 * This header is the ONLY input to bindgen (allowlisted by the prefixes
 * `cosmetic_ocio_` / `COSMETIC_OCIO_`); it includes no OCIO header, so the
 * Rust bindings do not depend on OCIO's C++ ABI.
 *
 * Contract of every function:
 *   - returns COSMETIC_OCIO_OK (0) or one of the COSMETIC_OCIO_ERR_* codes;
 *   - never lets a C++ exception escape (each body is inside try/catch);
 *   - on failure, stores a message in a thread-local buffer that
 *     cosmetic_ocio_last_error() returns and cosmetic_ocio_clear_error() empties
 *     (the git2 `try_call!` pattern: the Rust side reads it right after the call,
 *     on the same thread);
 *   - `const char *` results point into storage owned by the object passed in and
 *     stay valid while that object lives (callers copy them at once).
 *
 * Regenerate the Rust side (src/sys.rs) after editing: scripts/regen-bindings.sh.
 */
#ifndef COSMETIC_OCIO_H
#define COSMETIC_OCIO_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Status codes. */
#define COSMETIC_OCIO_OK 0
/* An OCIO::Exception (bad config, bad transform, ...). */
#define COSMETIC_OCIO_ERR_OCIO 1
/* An OCIO::ExceptionMissingFile (config, LUT or other file not found). */
#define COSMETIC_OCIO_ERR_MISSING_FILE 2
/* A colour space or role name the config does not know. */
#define COSMETIC_OCIO_ERR_NOT_FOUND 3
/* A null pointer or an out-of-range argument. */
#define COSMETIC_OCIO_ERR_INVALID_ARGUMENT 4
/* Another std::exception (std::bad_alloc, ...). */
#define COSMETIC_OCIO_ERR_STD 5
/* Something thrown that is not a std::exception. */
#define COSMETIC_OCIO_ERR_UNKNOWN 6

/* Optimisation levels for cosmetic_ocio_processor_cpu (mapped to OCIO's
 * OptimizationFlags inside the shim, so this ABI does not depend on their values). */
#define COSMETIC_OCIO_OPT_NONE 0     /* OCIO::OPTIMIZATION_NONE */
#define COSMETIC_OCIO_OPT_LOSSLESS 1 /* OCIO::OPTIMIZATION_LOSSLESS */
#define COSMETIC_OCIO_OPT_DEFAULT 2  /* OCIO::OPTIMIZATION_DEFAULT (= VERY_GOOD) */
#define COSMETIC_OCIO_OPT_GOOD 3     /* OCIO::OPTIMIZATION_GOOD */
#define COSMETIC_OCIO_OPT_DRAFT 4    /* OCIO::OPTIMIZATION_DRAFT */

/* A loaded config (holds an OCIO::ConstConfigRcPtr). */
typedef struct cosmetic_ocio_config cosmetic_ocio_config;
/* A processor between two colour spaces (holds an OCIO::ConstProcessorRcPtr). */
typedef struct cosmetic_ocio_processor cosmetic_ocio_processor;
/* A CPU processor with F32 in and out (holds an OCIO::ConstCPUProcessorRcPtr). */
typedef struct cosmetic_ocio_cpu_processor cosmetic_ocio_cpu_processor;

/* Error of the last failed call on this thread, or NULL; valid until the next
 * shim call on this thread. */
const char *cosmetic_ocio_last_error(void);
void cosmetic_ocio_clear_error(void);

/* OCIO's version string, e.g. "2.1.2" (static storage). */
int cosmetic_ocio_version(const char **out);

int cosmetic_ocio_config_from_file(const char *path, cosmetic_ocio_config **out);
int cosmetic_ocio_config_from_string(const char *yaml, cosmetic_ocio_config **out);
/* OCIO::Config::CreateFromEnv(): $OCIO, or OCIO's raw config when unset. */
int cosmetic_ocio_config_from_env(cosmetic_ocio_config **out);
/* Frees a config; NULL is allowed. Processors made from it stay valid. */
int cosmetic_ocio_config_free(cosmetic_ocio_config *config);

/* OCIO::Config::validate(). */
int cosmetic_ocio_config_validate(const cosmetic_ocio_config *config);
/* The config's name (may be ""). */
int cosmetic_ocio_config_name(const cosmetic_ocio_config *config, const char **out);
/* Active colour spaces. */
int cosmetic_ocio_config_num_colorspaces(const cosmetic_ocio_config *config, int *out);
int cosmetic_ocio_config_colorspace_name(const cosmetic_ocio_config *config, int index,
                                         const char **out);
/* Roles and the colour space each maps to. */
int cosmetic_ocio_config_num_roles(const cosmetic_ocio_config *config, int *out);
int cosmetic_ocio_config_role(const cosmetic_ocio_config *config, int index,
                              const char **role, const char **colorspace);
/* Resolves a colour-space name, alias or role to the colour space's own name and its
 * isdata flag; COSMETIC_OCIO_ERR_NOT_FOUND when the config knows no such name. */
int cosmetic_ocio_config_resolve(const cosmetic_ocio_config *config, const char *name,
                                 const char **canonical, int *is_data);

/* The processor from colour space (or role) `src` to `dst` (OCIO::Config::getProcessor);
 * COSMETIC_OCIO_ERR_NOT_FOUND when either name is unknown. */
int cosmetic_ocio_processor_create(const cosmetic_ocio_config *config, const char *src,
                                   const char *dst, cosmetic_ocio_processor **out);
/* Frees a processor; NULL is allowed. CPU processors made from it stay valid. */
int cosmetic_ocio_processor_free(cosmetic_ocio_processor *processor);
/* A CPU processor, F32 in and out, optimised at `level` (COSMETIC_OCIO_OPT_*). */
int cosmetic_ocio_processor_cpu(const cosmetic_ocio_processor *processor, int level,
                                cosmetic_ocio_cpu_processor **out);

/* Frees a CPU processor; NULL is allowed. */
int cosmetic_ocio_cpu_free(cosmetic_ocio_cpu_processor *cpu);
int cosmetic_ocio_cpu_is_noop(const cosmetic_ocio_cpu_processor *cpu, int *out);
/* Cache id (identifies the optimised op list; static while `cpu` lives). */
int cosmetic_ocio_cpu_cache_id(const cosmetic_ocio_cpu_processor *cpu, const char **out);
/* Applies in place to `npixels` packed RGB (3 floats each) or RGBA (4 floats) pixels.
 * Thread-safe: OCIO's CPUProcessor::apply is const and keeps no per-call state
 * (no one can change a dynamic property through this ABI). */
int cosmetic_ocio_cpu_apply_rgb(const cosmetic_ocio_cpu_processor *cpu, float *data,
                                size_t npixels);
int cosmetic_ocio_cpu_apply_rgba(const cosmetic_ocio_cpu_processor *cpu, float *data,
                                 size_t npixels);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* COSMETIC_OCIO_H */
