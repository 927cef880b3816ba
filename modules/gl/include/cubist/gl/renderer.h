#pragma once
// The OpenGL back end: draws a draw::DrawList offscreen into the same float image as the CPU
// rasteriser (cubist::render), premultiplied "over" in linear light, in list order, into an
// RGBA32F framebuffer read back as R, G, B, A (+ id). The context is made with EGL (Mesa's
// surfaceless platform, then an EGL device, then the default display), or GLX under $DISPLAY;
// no window is needed. See modules/gl/README.md for the exactness contract.
//
// No GL or EGL header is included here: a viewer that wants the frame as a texture asks for
// its GL name (colourTexture) and makes the renderer's context current itself.
#include <cubist/core/image.h>
#include <cubist/draw/drawlist.h>

#include <cstdint>
#include <memory>
#include <string>

namespace cubist::gl {

struct ContextOptions {
    /// Which platform makes the context: "auto" (surfaceless, device, default, glx in turn),
    /// "surfaceless" (EGL_MESA_platform_surfaceless), "device" or "device:N" (the N-th EGL
    /// device, EGL_EXT_platform_device), "default" (eglGetDisplay(EGL_DEFAULT_DISPLAY)) or
    /// "glx" (GLX on $DISPLAY, a pbuffer). Empty: $CUBIST_GL_PLATFORM, else "auto".
    std::string platform;
};

struct DrawOptions {
    bool idChannel = false; ///< add "id": the id of the topmost primitive covering the pixel
                            ///< with opacity >= 0.5 (0 for the background), as the CPU does
};

struct DrawStats {
    double uploadMs = 0; ///< the layers on the calling thread: checks, the cells' tile search,
                         ///< buffers and texture uploads, issuing the draws (llvmpipe runs its
                         ///< vertex stage here too)
    double drawMs = 0;   ///< waiting for the frame to be drawn (glFinish)
    double readMs = 0;   ///< reading the framebuffer back into the image
    int drawCalls = 0;
    std::int64_t cellInstances = 0; ///< cell layers: quads drawn (a cell's run of tiles in a row)
};

/// An OpenGL 4.3 core context and the framebuffer, shaders, textures and buffers that draw
/// lists need, kept between frames. One renderer per thread: the context is made current on
/// the thread that calls draw.
class Renderer {
public:
    /// Throws ValueError naming what failed (platform, EGL/GLX call and error code, or a
    /// missing GL version) when no context can be made.
    explicit Renderer(const ContextOptions& = {});
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    /// Channels R, G, B, A (+ id), row 0 at the top. Throws ValueError for a primitive that
    /// names a texture the list does not have, and for a pixel layer of the wrong size (the
    /// CPU rasteriser's messages).
    void draw(const draw::DrawList&, Image& out, const DrawOptions& = {}, DrawStats* = nullptr);
    Image draw(const draw::DrawList& d, const DrawOptions& o = {})
    {
        Image img;
        draw(d, img, o);
        return img;
    }

    /// Draws into the framebuffer only (no read-back): for a viewer that shows colourTexture.
    void render(const draw::DrawList&, const DrawOptions& = {}, DrawStats* = nullptr);

    /// The platform, vendor, renderer and GL version, e.g.
    /// "EGL surfaceless: Mesa llvmpipe (LLVM 15.0.6, 256 bits), OpenGL 4.5 (Core Profile) Mesa 22.3.6".
    const std::string& description() const;
    /// Makes the renderer's context current on the calling thread.
    void makeCurrent();
    /// The GL name of the RGBA32F texture (premultiplied, row 0 at the bottom, GL's way) that
    /// holds the last frame drawn, in this renderer's context; 0 before the first draw.
    unsigned colourTexture() const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

} // namespace cubist::gl
