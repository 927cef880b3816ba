#include "context.h"

#include <cubist/core/error.h>

#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GL_GLEXT_PROTOTYPES
#include <GL/glcorearb.h>
#ifdef CUBIST_GL_HAVE_GLX
#include <GL/glx.h>
#include <X11/Xlib.h>
#endif

#include <cstdlib>
#include <cstring>
#include <vector>

namespace cubist::gl::detail {

namespace {

std::string eglErrorName(EGLint e)
{
    switch (e) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CURRENT_SURFACE: return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_NATIVE_PIXMAP: return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW: return "EGL_BAD_NATIVE_WINDOW";
    case EGL_CONTEXT_LOST: return "EGL_CONTEXT_LOST";
    default: return "EGL error " + std::to_string(e);
    }
}

/// A failed step of one platform: thrown inside and collected by createContext.
struct Failure {
    std::string what;
};
[[noreturn]] void fail(const std::string& what) { throw Failure{what}; }
[[noreturn]] void failEgl(const char* call) { fail(std::string(call) + " failed (" + eglErrorName(eglGetError()) + ")"); }

bool hasExtension(const char* list, const char* name)
{
    if (!list) return false;
    const std::size_t n = std::strlen(name);
    for (const char* p = list; (p = std::strstr(p, name)); p += n)
        if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == 0)) return true;
    return false;
}

/// The GL version of the current context, checked against 4.3 (SSBOs, doubles in shaders).
std::string checkVersion()
{
    const char* v = reinterpret_cast<const char*>(glGetString(GL_VERSION));
    const char* r = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    if (!v) fail("glGetString(GL_VERSION) returned nothing");
    GLint major = 0, minor = 0;
    glGetIntegerv(GL_MAJOR_VERSION, &major);
    glGetIntegerv(GL_MINOR_VERSION, &minor);
    if (major * 10 + minor < 43) fail(std::string("OpenGL ") + v + " (expected 4.3 or newer)");
    return std::string(r ? r : "unknown renderer") + ", OpenGL " + v;
}

class EglContext final : public Context {
public:
    /// kind: "surfaceless", "device" (index `device`) or "default".
    EglContext(const std::string& kind, int device)
    {
        try {
            init(kind, device);
        } catch (...) {
            release();
            throw;
        }
    }
    ~EglContext() override { release(); }
    void makeCurrent() override
    {
        if (eglGetCurrentContext() == mContext) return;
        if (!eglMakeCurrent(mDisplay, mSurface, mSurface, mContext))
            throw ValueError("OpenGL context: eglMakeCurrent failed (" + eglErrorName(eglGetError()) + ")");
    }

private:
    void init(const std::string& kind, int device)
    {
        const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
        auto getPlatformDisplay = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
        std::string name = "EGL " + kind;
        if (kind == "surfaceless") {
            if (!hasExtension(client, "EGL_MESA_platform_surfaceless") || !getPlatformDisplay)
                fail("EGL_MESA_platform_surfaceless is not offered by this EGL");
            mDisplay = getPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
        } else if (kind == "device") {
            auto queryDevices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
            if (!hasExtension(client, "EGL_EXT_platform_device") || !queryDevices || !getPlatformDisplay)
                fail("EGL_EXT_platform_device is not offered by this EGL");
            EGLint n = 0;
            if (!queryDevices(0, nullptr, &n)) failEgl("eglQueryDevicesEXT");
            std::vector<EGLDeviceEXT> devices(std::size_t(n > 0 ? n : 1));
            if (!queryDevices(n, devices.data(), &n)) failEgl("eglQueryDevicesEXT");
            if (device < 0 || device >= n)
                fail("EGL device " + std::to_string(device) + " asked for, " + std::to_string(n) +
                     " present (expected 0.." + std::to_string(n - 1) + ")");
            mDisplay = getPlatformDisplay(EGL_PLATFORM_DEVICE_EXT, devices[std::size_t(device)], nullptr);
            name += " " + std::to_string(device);
        } else {
            mDisplay = eglGetDisplay(EGL_DEFAULT_DISPLAY);
        }
        if (mDisplay == EGL_NO_DISPLAY) failEgl("eglGetPlatformDisplay");
        EGLint major = 0, minor = 0;
        if (!eglInitialize(mDisplay, &major, &minor)) {
            mDisplay = EGL_NO_DISPLAY;
            failEgl("eglInitialize");
        }
        mInitialized = true;
        if (!eglBindAPI(EGL_OPENGL_API)) failEgl("eglBindAPI(EGL_OPENGL_API)");
        const char* ext = eglQueryString(mDisplay, EGL_EXTENSIONS);
        const bool surfaceless = hasExtension(ext, "EGL_KHR_surfaceless_context");
        // A config for a pbuffer where surfaceless contexts are not offered, else any config
        // that renders OpenGL (or none, with EGL_KHR_no_config_context).
        const EGLint attrs[] = {EGL_SURFACE_TYPE, surfaceless ? 0 : EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT,
                                EGL_NONE};
        EGLConfig config = nullptr;
        EGLint count = 0;
        if (!eglChooseConfig(mDisplay, attrs, &config, 1, &count)) failEgl("eglChooseConfig");
        if (count < 1) {
            if (!surfaceless || !hasExtension(ext, "EGL_KHR_no_config_context"))
                fail("eglChooseConfig found no config that renders OpenGL");
            config = EGL_NO_CONFIG_KHR;
        }
        const EGLint ctxAttrs[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 3,
                                   EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
        mContext = eglCreateContext(mDisplay, config, EGL_NO_CONTEXT, ctxAttrs);
        if (mContext == EGL_NO_CONTEXT) failEgl("eglCreateContext(OpenGL 4.3 core)");
        if (!surfaceless) {
            const EGLint pb[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
            mSurface = eglCreatePbufferSurface(mDisplay, config, pb);
            if (mSurface == EGL_NO_SURFACE) failEgl("eglCreatePbufferSurface");
        }
        if (!eglMakeCurrent(mDisplay, mSurface, mSurface, mContext)) failEgl("eglMakeCurrent");
        mDescription = name + ": " + checkVersion();
    }
    void release()
    {
        if (mDisplay == EGL_NO_DISPLAY) return;
        eglMakeCurrent(mDisplay, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        if (mSurface != EGL_NO_SURFACE) eglDestroySurface(mDisplay, mSurface);
        if (mContext != EGL_NO_CONTEXT) eglDestroyContext(mDisplay, mContext);
        if (mInitialized) eglTerminate(mDisplay);
        mDisplay = EGL_NO_DISPLAY;
    }

    EGLDisplay mDisplay = EGL_NO_DISPLAY;
    EGLContext mContext = EGL_NO_CONTEXT;
    EGLSurface mSurface = EGL_NO_SURFACE;
    bool mInitialized = false;
};

#ifdef CUBIST_GL_HAVE_GLX
/// X errors during creation are recorded, not fatal (Xlib's default handler exits).
bool gXError = false;
int recordXError(Display*, XErrorEvent*)
{
    gXError = true;
    return 0;
}

class GlxContext final : public Context {
public:
    GlxContext()
    {
        gXError = false;
        auto* previous = XSetErrorHandler(recordXError);
        try {
            init();
        } catch (...) {
            release();
            XSetErrorHandler(previous);
            throw;
        }
        XSetErrorHandler(previous);
    }
    ~GlxContext() override { release(); }
    void makeCurrent() override
    {
        if (glXGetCurrentContext() == mContext) return;
        if (!glXMakeContextCurrent(mDisplay, mPbuffer, mPbuffer, mContext))
            throw ValueError("OpenGL context: glXMakeContextCurrent failed");
    }

private:
    void init()
    {
        const char* env = std::getenv("DISPLAY");
        if (!env || !*env) fail("DISPLAY is not set");
        mDisplay = XOpenDisplay(nullptr);
        if (!mDisplay) fail(std::string("XOpenDisplay(") + env + ") failed");
        const int fbAttrs[] = {GLX_DRAWABLE_TYPE, GLX_PBUFFER_BIT, GLX_RENDER_TYPE, GLX_RGBA_BIT, None};
        int n = 0;
        GLXFBConfig* configs = glXChooseFBConfig(mDisplay, DefaultScreen(mDisplay), fbAttrs, &n);
        if (!configs || n < 1) fail("glXChooseFBConfig found no pbuffer config");
        const GLXFBConfig config = configs[0];
        XFree(configs);
        using CreateContextAttribs = GLXContext (*)(Display*, GLXFBConfig, GLXContext, Bool, const int*);
        auto create = reinterpret_cast<CreateContextAttribs>(
            glXGetProcAddress(reinterpret_cast<const GLubyte*>("glXCreateContextAttribsARB")));
        if (!create) fail("glXCreateContextAttribsARB is not offered");
        const int ctxAttrs[] = {0x2091 /*GLX_CONTEXT_MAJOR_VERSION_ARB*/, 4, 0x2092 /*MINOR*/, 3,
                                0x9126 /*GLX_CONTEXT_PROFILE_MASK_ARB*/, 1 /*CORE*/, None};
        mContext = create(mDisplay, config, nullptr, True, ctxAttrs);
        XSync(mDisplay, False);
        if (!mContext || gXError) fail("glXCreateContextAttribsARB(OpenGL 4.3 core) failed");
        const int pbAttrs[] = {GLX_PBUFFER_WIDTH, 1, GLX_PBUFFER_HEIGHT, 1, None};
        mPbuffer = glXCreatePbuffer(mDisplay, config, pbAttrs);
        if (!mPbuffer) fail("glXCreatePbuffer failed");
        if (!glXMakeContextCurrent(mDisplay, mPbuffer, mPbuffer, mContext)) fail("glXMakeContextCurrent failed");
        mDescription = std::string("GLX on ") + env + ": " + checkVersion();
    }
    void release()
    {
        if (!mDisplay) return;
        glXMakeContextCurrent(mDisplay, None, None, nullptr);
        if (mPbuffer) glXDestroyPbuffer(mDisplay, mPbuffer);
        if (mContext) glXDestroyContext(mDisplay, mContext);
        XCloseDisplay(mDisplay);
        mDisplay = nullptr;
    }

    Display* mDisplay = nullptr;
    GLXContext mContext = nullptr;
    GLXPbuffer mPbuffer = 0;
};
#endif

std::unique_ptr<Context> make(const std::string& kind, int device)
{
    if (kind == "glx") {
#ifdef CUBIST_GL_HAVE_GLX
        return std::make_unique<GlxContext>();
#else
        fail("this build has no GLX (X11 was not found when it was configured)");
#endif
    }
    return std::make_unique<EglContext>(kind, device);
}

} // namespace

std::unique_ptr<Context> createContext(const std::string& platformIn)
{
    std::string platform = platformIn;
    const char* env = std::getenv("CUBIST_GL_PLATFORM");
    const bool fromEnv = platform.empty() && env && *env;
    if (platform.empty()) platform = fromEnv ? env : "auto";
    const std::string named = fromEnv ? "CUBIST_GL_PLATFORM=" + platform : "platform " + platform;
    std::vector<std::pair<std::string, int>> tries;
    if (platform == "auto") tries = {{"surfaceless", 0}, {"device", 0}, {"default", 0}, {"glx", 0}};
    else if (platform == "surfaceless" || platform == "default" || platform == "glx" || platform == "device")
        tries = {{platform, 0}};
    else if (platform.rfind("device:", 0) == 0) {
        const std::string n = platform.substr(7);
        char* end = nullptr;
        const long v = std::strtol(n.c_str(), &end, 10);
        if (n.empty() || *end || v < 0 || v > 1 << 20)
            throw ValueError("OpenGL context: " + named + " (expected device:N with N a device index >= 0)");
        tries = {{"device", int(v)}};
    } else
        throw ValueError("OpenGL context: " + named + " (expected auto, surfaceless, device, device:N, default or glx)");
    std::string failures;
    for (const auto& [kind, device] : tries) {
        try {
            return make(kind, device);
        } catch (const Failure& f) {
            if (!failures.empty()) failures += "; ";
            failures += kind + ": " + f.what;
        }
    }
    throw ValueError("OpenGL context could not be created (" + named + "): " + failures);
}

} // namespace cubist::gl::detail
