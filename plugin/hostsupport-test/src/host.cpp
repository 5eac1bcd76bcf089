// A minimal OpenFX host on the reference HostSupport library (openfx/HostSupport, from
// the openfx-sys 0.1.0 package): it finds the plugin bundle through the library's
// plugin cache, creates a General or Filter instance, hands it float RGBA images from
// memory and renders one frame — a second host, independent of the Rust harness, for
// the CosmeticTransfer plugin (issue 6). Modelled on HostSupport/examples/hostDemo.
//
// The one entry point, cosmetic_hs_render, catches every exception (STYLE.md: every
// C++ shim function catches exceptions) and reports it as a status and a message.

#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>

#include "ofxCore.h"
#include "ofxImageEffect.h"

// HostSupport's headers depend on each other in this order (as hostDemo.cpp has them).
#include "ofxhBinary.h"
#include "ofxhPropertySuite.h"
#include "ofxhClip.h"
#include "ofxhParam.h"
#include "ofxhMemory.h"
#include "ofxhImageEffect.h"
#include "ofxhPluginAPICache.h"
#include "ofxhPluginCache.h"
#include "ofxhHost.h"
#include "ofxhImageEffectAPI.h"

extern "C" {
/// A float RGBA image: rows from y1 (bottom) up, x1..x2, packed (row bytes = 16 * width).
struct hs_image {
    int x1, y1, x2, y2;
    const float *rgba;
};
struct hs_param {
    const char *name;
    const char *value;
};
}

namespace {

using namespace OFX::Host;

/// What one render reads and writes.
struct Frame {
    const hs_image *source;
    const hs_image *before;
    const hs_image *after;
    float *output; // source's bounds
};

std::string g_messages; // every message the plugin posted, one a line

void vappend(const char *type, const char *format, va_list args) {
    char buf[4096];
    vsnprintf(buf, sizeof buf, format ? format : "", args);
    g_messages += std::string(type ? type : "") + ": " + buf + "\n";
}

class Effect;

class Img : public ImageEffect::Image {
  public:
    Img(ImageEffect::ClipInstance &clip, const hs_image &im, float *data) : ImageEffect::Image(clip) {
        setDoubleProperty(kOfxImageEffectPropRenderScale, 1.0, 0);
        setDoubleProperty(kOfxImageEffectPropRenderScale, 1.0, 1);
        setPointerProperty(kOfxImagePropData, data);
        int r[4] = {im.x1, im.y1, im.x2, im.y2};
        for (int i = 0; i < 4; ++i) {
            setIntProperty(kOfxImagePropBounds, r[i], i);
            setIntProperty(kOfxImagePropRegionOfDefinition, r[i], i);
        }
        setIntProperty(kOfxImagePropRowBytes, (im.x2 - im.x1) * 4 * (int)sizeof(float));
    }
};

class Clip : public ImageEffect::ClipInstance {
    Effect *_fx;
    std::string _name;

  public:
    Clip(Effect *fx, ImageEffect::ClipDescriptor *d);
    const hs_image *image() const;
    const std::string &getUnmappedBitDepth() const {
        static const std::string v(kOfxBitDepthFloat);
        return v;
    }
    const std::string &getUnmappedComponents() const {
        static const std::string v(kOfxImageComponentRGBA);
        return v;
    }
    const std::string &getPremult() const {
        static const std::string v(kOfxImageUnPreMultiplied);
        return v;
    }
    double getAspectRatio() const { return 1.0; }
    double getFrameRate() const { return 25.0; }
    void getFrameRange(double &a, double &b) const {
        a = 0;
        b = 2000;
    }
    const std::string &getFieldOrder() const {
        static const std::string v(kOfxImageFieldNone);
        return v;
    }
    bool getConnected() const { return image() != 0; }
    double getUnmappedFrameRate() const { return 25.0; }
    void getUnmappedFrameRange(double &a, double &b) const { getFrameRange(a, b); }
    bool getContinuousSamples() const { return false; }
    ImageEffect::Image *getImage(OfxTime time, const OfxRectD *optionalBounds);
    OfxRectD getRegionOfDefinition(OfxTime) const {
        OfxRectD r = {0, 0, 0, 0};
        if (const hs_image *im = image()) {
            r.x1 = im->x1;
            r.y1 = im->y1;
            r.x2 = im->x2;
            r.y2 = im->y2;
        }
        return r;
    }
};

class DoubleP : public Param::DoubleInstance {
    double _v;

  public:
    DoubleP(Param::Descriptor &d, Param::SetInstance *s)
        : Param::DoubleInstance(d, s), _v(d.getProperties().getDoubleProperty(kOfxParamPropDefault)) {}
    OfxStatus get(double &v) { return v = _v, kOfxStatOK; }
    OfxStatus get(OfxTime, double &v) { return get(v); }
    OfxStatus set(double v) { return _v = v, kOfxStatOK; }
    OfxStatus set(OfxTime, double v) { return set(v); }
    OfxStatus derive(OfxTime, double &v) { return v = 0, kOfxStatOK; }
    OfxStatus integrate(OfxTime a, OfxTime b, double &v) { return v = _v * (b - a), kOfxStatOK; }
};

class BoolP : public Param::BooleanInstance {
    bool _v;

  public:
    BoolP(Param::Descriptor &d, Param::SetInstance *s)
        : Param::BooleanInstance(d, s), _v(d.getProperties().getIntProperty(kOfxParamPropDefault) != 0) {}
    OfxStatus get(bool &v) { return v = _v, kOfxStatOK; }
    OfxStatus get(OfxTime, bool &v) { return get(v); }
    OfxStatus set(bool v) { return _v = v, kOfxStatOK; }
    OfxStatus set(OfxTime, bool v) { return set(v); }
};

class StringP : public Param::StringInstance {
    std::string _v;

  public:
    StringP(Param::Descriptor &d, Param::SetInstance *s)
        : Param::StringInstance(d, s), _v(d.getProperties().getStringProperty(kOfxParamPropDefault)) {}
    OfxStatus get(std::string &v) { return v = _v, kOfxStatOK; }
    OfxStatus get(OfxTime, std::string &v) { return get(v); }
    OfxStatus set(const char *v) { return _v = v ? v : "", kOfxStatOK; }
    OfxStatus set(OfxTime, const char *v) { return set(v); }
};

class Effect : public ImageEffect::Instance {
  public:
    const Frame *frame;
    Effect(ImageEffect::ImageEffectPlugin *plugin, ImageEffect::Descriptor &desc, const std::string &context)
        : ImageEffect::Instance(plugin, desc, context, false), frame(0) {}
    const std::string &getDefaultOutputFielding() const {
        static const std::string v(kOfxImageFieldNone);
        return v;
    }
    ImageEffect::ClipInstance *newClipInstance(ImageEffect::Instance *, ImageEffect::ClipDescriptor *d, int) {
        return new Clip(this, d);
    }
    OfxStatus vmessage(const char *type, const char *, const char *format, va_list args) {
        vappend(type, format, args);
        return kOfxStatOK;
    }
    OfxStatus setPersistentMessage(const char *type, const char *id, const char *format, va_list args) {
        return vmessage(type, id, format, args);
    }
    OfxStatus clearPersistentMessage() { return kOfxStatOK; }
    void getProjectSize(double &x, double &y) const {
        x = frame ? frame->source->x2 - frame->source->x1 : 0;
        y = frame ? frame->source->y2 - frame->source->y1 : 0;
    }
    void getProjectOffset(double &x, double &y) const { x = y = 0; }
    void getProjectExtent(double &x, double &y) const { getProjectSize(x, y); }
    double getProjectPixelAspectRatio() const { return 1.0; }
    double getEffectDuration() const { return 2000.0; }
    double getFrameRate() const { return 25.0; }
    double getFrameRecursive() const { return 0.0; }
    void getRenderScaleRecursive(double &x, double &y) const { x = y = 1.0; }
    Param::Instance *newParam(const std::string &, Param::Descriptor &d) {
        const std::string &t = d.getType();
        if (t == kOfxParamTypeDouble) return new DoubleP(d, this);
        if (t == kOfxParamTypeBoolean) return new BoolP(d, this);
        if (t == kOfxParamTypeString) return new StringP(d, this);
        if (t == kOfxParamTypeGroup) return new Param::GroupInstance(d, this);
        if (t == kOfxParamTypePage) return new Param::PageInstance(d, this);
        throw std::runtime_error("this test host has no parameter type " + t);
    }
    OfxStatus editBegin(const std::string &) { return kOfxStatOK; }
    OfxStatus editEnd() { return kOfxStatOK; }
    void progressStart(const std::string &, const std::string &) {}
    void progressEnd() {}
    bool progressUpdate(double) { return true; }
    double timeLineGetTime() { return 0; }
    void timeLineGotoTime(double) {}
    void timeLineGetBounds(double &a, double &b) {
        a = 0;
        b = 2000;
    }
};

Clip::Clip(Effect *fx, ImageEffect::ClipDescriptor *d)
    : ImageEffect::ClipInstance(fx, *d), _fx(fx), _name(d->getName()) {}

const hs_image *Clip::image() const {
    const Frame *f = _fx->frame;
    if (!f) return 0;
    if (_name == "Source" || _name == "Output") return f->source;
    if (_name == "Before") return f->before;
    if (_name == "After") return f->after;
    return 0;
}

ImageEffect::Image *Clip::getImage(OfxTime, const OfxRectD *) {
    const hs_image *im = image();
    if (!im) return 0;
    float *data = _name == "Output" ? _fx->frame->output : const_cast<float *>(im->rgba);
    return new Img(*this, *im, data);
}

class TestHost : public ImageEffect::Host {
  public:
    TestHost() {
        _properties.setStringProperty(kOfxPropName, "org.cosmetic.hostsupport-test");
        _properties.setStringProperty(kOfxPropLabel, "HostSupport test host");
        _properties.setIntProperty(kOfxImageEffectHostPropIsBackground, 1);
        _properties.setIntProperty(kOfxImageEffectPropSupportsOverlays, 0);
        _properties.setIntProperty(kOfxImageEffectPropSupportsMultiResolution, 1);
        _properties.setIntProperty(kOfxImageEffectPropSupportsTiles, 1);
        _properties.setIntProperty(kOfxImageEffectPropTemporalClipAccess, 0);
        _properties.setStringProperty(kOfxImageEffectPropSupportedComponents, kOfxImageComponentRGBA, 0);
        _properties.setStringProperty(kOfxImageEffectPropSupportedComponents, kOfxImageComponentAlpha, 1);
        _properties.setStringProperty(kOfxImageEffectPropSupportedContexts, kOfxImageEffectContextFilter, 0);
        _properties.setStringProperty(kOfxImageEffectPropSupportedContexts, kOfxImageEffectContextGeneral, 1);
        _properties.setIntProperty(kOfxImageEffectPropSupportsMultipleClipDepths, 0);
        _properties.setIntProperty(kOfxImageEffectPropSupportsMultipleClipPARs, 0);
        _properties.setIntProperty(kOfxImageEffectPropSetableFrameRate, 0);
        _properties.setIntProperty(kOfxImageEffectPropSetableFielding, 0);
    }
    ImageEffect::Instance *newInstance(void *, ImageEffect::ImageEffectPlugin *plugin,
                                       ImageEffect::Descriptor &desc, const std::string &context) {
        return new Effect(plugin, desc, context);
    }
    ImageEffect::Descriptor *makeDescriptor(ImageEffect::ImageEffectPlugin *plugin) {
        return new ImageEffect::Descriptor(plugin);
    }
    ImageEffect::Descriptor *makeDescriptor(const ImageEffect::Descriptor &root,
                                            ImageEffect::ImageEffectPlugin *plugin) {
        return new ImageEffect::Descriptor(root, plugin);
    }
    ImageEffect::Descriptor *makeDescriptor(const std::string &bundle, ImageEffect::ImageEffectPlugin *plugin) {
        return new ImageEffect::Descriptor(bundle, plugin);
    }
    OfxStatus vmessage(const char *type, const char *, const char *format, va_list args) {
        vappend(type, format, args);
        return kOfxStatOK;
    }
    OfxStatus setPersistentMessage(const char *type, const char *id, const char *format, va_list args) {
        return vmessage(type, id, format, args);
    }
    OfxStatus clearPersistentMessage() { return kOfxStatOK; }
};

void report(char *err, int len, const std::string &s) {
    if (err && len > 0) snprintf(err, (size_t)len, "%s", s.c_str());
}

} // namespace

extern "C" int cosmetic_hs_render(const char *plugin_dir, const char *plugin_id, const char *context,
                                  const hs_image *source, const hs_image *before, const hs_image *after,
                                  const hs_param *params, int n_params, double time, float *output, char *err,
                                  int err_len) {
    try {
        static std::once_flag once;
        static TestHost *host = 0;
        static ImageEffect::PluginCache *cache = 0;
        std::call_once(once, [&] {
            OFX::Host::PluginCache *pc = OFX::Host::PluginCache::getPluginCache();
            pc->setCacheVersion("cosmeticHostSupportTest1");
            host = new TestHost();
            cache = new ImageEffect::PluginCache(*host);
            cache->registerInCache(*pc);
            pc->addFileToPath(plugin_dir);
            pc->scanPluginFiles();
        });
        g_messages.clear();
        ImageEffect::ImageEffectPlugin *plugin = cache->getPluginById(plugin_id);
        if (!plugin) {
            report(err, err_len, std::string("no plugin ") + plugin_id + " found under " + plugin_dir);
            return -2;
        }
        Frame frame = {source, before, after, output};
        std::unique_ptr<ImageEffect::Instance> inst(plugin->createInstance(context, 0));
        if (!inst) {
            report(err, err_len, std::string("the plugin has no context ") + context + "\n" + g_messages);
            return -3;
        }
        Effect *fx = dynamic_cast<Effect *>(inst.get());
        fx->frame = &frame;
        for (int i = 0; i < n_params; ++i) {
            Param::Instance *p = inst->getParam(params[i].name);
            if (!p) {
                report(err, err_len, std::string("no parameter ") + params[i].name);
                return -4;
            }
            if (DoubleP *d = dynamic_cast<DoubleP *>(p)) d->set(strtod(params[i].value, 0));
            else if (BoolP *b = dynamic_cast<BoolP *>(p)) b->set(atoi(params[i].value) != 0);
            else if (StringP *s = dynamic_cast<StringP *>(p)) s->set(params[i].value);
        }
        OfxStatus st = inst->createInstanceAction();
        if (st != kOfxStatOK && st != kOfxStatReplyDefault) {
            report(err, err_len, "createInstance failed\n" + g_messages);
            return st;
        }
        if (!inst->getClipPreferences()) {
            report(err, err_len, "getClipPreferences failed\n" + g_messages);
            return -5;
        }
        OfxPointD rs = {1.0, 1.0};
        OfxRectD rod;
        st = inst->getRegionOfDefinitionAction(time, rs, rod);
        if (st != kOfxStatOK && st != kOfxStatReplyDefault) {
            report(err, err_len, "getRegionOfDefinition failed\n" + g_messages);
            return st;
        }
        OfxRectI win = {source->x1, source->y1, source->x2, source->y2};
        OfxRectD roi = {(double)win.x1, (double)win.y1, (double)win.x2, (double)win.y2};
        std::map<ImageEffect::ClipInstance *, OfxRectD> rois;
        st = inst->getRegionOfInterestAction(time, rs, roi, rois);
        if (st != kOfxStatOK && st != kOfxStatReplyDefault) {
            report(err, err_len, "getRegionsOfInterest failed\n" + g_messages);
            return st;
        }
        inst->beginRenderAction(time, time, 1.0, false, rs, true, false);
        st = inst->renderAction(time, kOfxImageFieldNone, win, rs, true, false, false);
        inst->endRenderAction(time, time, 1.0, false, rs, true, false);
        char rodtext[256];
        snprintf(rodtext, sizeof rodtext, "rod %g %g %g %g; rois %d\n", rod.x1, rod.y1, rod.x2, rod.y2,
                 (int)rois.size());
        report(err, err_len, rodtext + g_messages);
        fx->frame = 0;
        return st;
    } catch (const std::exception &e) {
        report(err, err_len, std::string("exception: ") + e.what() + "\n" + g_messages);
        return -1;
    } catch (...) {
        report(err, err_len, "unknown exception\n" + g_messages);
        return -1;
    }
}
