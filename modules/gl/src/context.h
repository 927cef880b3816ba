#pragma once
// An offscreen OpenGL 4.3 core context: EGL (surfaceless, device, default display) or GLX
// (a pbuffer on $DISPLAY). Internal to the gl module.
#include <memory>
#include <string>

namespace cubist::gl::detail {

class Context {
public:
    virtual ~Context() = default;
    virtual void makeCurrent() = 0;
    const std::string& description() const { return mDescription; }

protected:
    std::string mDescription;
};

/// Throws ValueError naming the platform and the call that failed (every platform tried, for
/// "auto").
std::unique_ptr<Context> createContext(const std::string& platform);

} // namespace cubist::gl::detail
