#include <cubist/gl/renderer.h>

#include "context.h"
#include "shaders.h"

#include <cubist/core/error.h>
#include <cubist/draw/sample.h>

#define GL_GLEXT_PROTOTYPES
#include <GL/glcorearb.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <type_traits>
#include <unordered_map>

namespace cubist::gl {

using namespace cubist::draw;

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

/// floor and ceil to int of any value, NaN and infinities included, as the CPU rasteriser's
/// pxFloor / pxCeil (clamped far outside any frame; NaN goes to the low end).
inline double pxClamp(double v) { return v > -1e8 ? (v < 1e8 ? v : 1e8) : -1e8; }
inline int pxFloor(double v) { return int(std::floor(pxClamp(v))); }
inline int pxCeil(double v) { return int(std::ceil(pxClamp(v))); }

/// Texture units: the pools of the three roles (shaders.h's uTexA, uTexB, uTexM), the sprite
/// atlas, the pixel layer's three.
constexpr int kRoles = 3;
constexpr int kAtlasUnit = 3, kPixelColourUnit = 4, kPixelOpacityUnit = 5, kPixelIdUnit = 6;
/// Cell layers: the (cell, tile) pairs are found per tile of this many pixels.
constexpr int kCellTile = 16;
/// A pooled texture not used by the last this many draws may give its slot to another.
constexpr std::uint64_t kKeepDraws = 2;

std::string oneLine(std::string s)
{
    for (char& c : s)
        if (c == '\n' || c == '\r') c = ' ';
    while (!s.empty() && s.back() == ' ') s.pop_back();
    return s;
}

void checkGl(const char* what)
{
    const GLenum e = glGetError();
    if (e != GL_NO_ERROR) {
        char hex[16];
        std::snprintf(hex, sizeof hex, "0x%04x", unsigned(e));
        throw ValueError(std::string("OpenGL back end: ") + what + " failed (GL error " + hex + ")");
    }
}

GLuint compile(GLenum type, const std::string& src, const char* name)
{
    const GLuint s = glCreateShader(type);
    const char* p = src.c_str();
    glShaderSource(s, 1, &p, nullptr);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        GLint n = 0;
        glGetShaderiv(s, GL_INFO_LOG_LENGTH, &n);
        std::string log(std::size_t(std::max(n, 1)), '\0');
        glGetShaderInfoLog(s, n, nullptr, log.data());
        glDeleteShader(s);
        throw ValueError(std::string("OpenGL back end: the ") + name + " shader does not compile: " + oneLine(log.c_str()));
    }
    return s;
}

GLuint program(const std::string& vs, const std::string& fs, const char* name)
{
    const GLuint v = compile(GL_VERTEX_SHADER, vs, name), f = compile(GL_FRAGMENT_SHADER, fs, name);
    const GLuint p = glCreateProgram();
    glAttachShader(p, v);
    glAttachShader(p, f);
    glLinkProgram(p);
    glDeleteShader(v);
    glDeleteShader(f);
    GLint ok = 0;
    glGetProgramiv(p, GL_LINK_STATUS, &ok);
    if (!ok) {
        GLint n = 0;
        glGetProgramiv(p, GL_INFO_LOG_LENGTH, &n);
        std::string log(std::size_t(std::max(n, 1)), '\0');
        glGetProgramInfoLog(p, n, nullptr, log.data());
        glDeleteProgram(p);
        throw ValueError(std::string("OpenGL back end: the ") + name + " program does not link: " + oneLine(log.c_str()));
    }
    return p;
}

GLenum formatOf(int channels)
{
    switch (channels) {
    case 1: return GL_RED;
    case 2: return GL_RG;
    case 3: return GL_RGB;
    default: return GL_RGBA;
    }
}
GLenum internalOf(int channels)
{
    switch (channels) {
    case 1: return GL_R32F;
    case 2: return GL_RG32F;
    case 3: return GL_RGB32F;
    default: return GL_RGBA32F;
    }
}

/// The CPU rasteriser's texture check (same words): a valid index of a non-empty texture
/// with at least `channels` channels; null for -1.
const Texture* checkedTexture(const DrawList& d, int i, int channels, const char* what)
{
    if (i < 0) return nullptr;
    if (i >= int(d.textures.size()) || !d.textures[i])
        throw ValueError(std::string(what) + " names texture " + std::to_string(i) + " but the draw list has " +
                         std::to_string(d.textures.size()));
    const Texture* t = d.textures[i].get();
    if (t->width <= 0 || t->height <= 0 || t->channels < channels ||
        t->data.size() < std::size_t(t->width) * t->height * t->channels)
        throw ValueError(std::string(what) + ": texture " + t->name + " is empty or has too few channels");
    if (t->channels > 4)
        throw ValueError(std::string(what) + ": texture " + t->name + " has " + std::to_string(t->channels) +
                         " channels (expected 1 to 4 for the OpenGL back end)");
    return t;
}

/// Point-to-segment distance in double, for the cell search bounds (the CPU's pointSegD).
inline double pointSegD(const Cell& c, double px, double py)
{
    const double dx = double(c.bx) - c.ax, dy = double(c.by) - c.ay, L2 = dx * dx + dy * dy;
    const double u = L2 > 0 ? std::clamp(((px - c.ax) * dx + (py - c.ay) * dy) / L2, 0.0, 1.0) : 0.0;
    return std::hypot(c.ax + u * dx - px, c.ay + u * dy - py);
}

/// A growable GL buffer bound as a shader storage block.
struct Ssbo {
    GLuint name = 0;
    GLsizeiptr capacity = 0;
    template <class T>
    void upload(const std::vector<T>& v, GLuint binding)
    {
        if (!name) glGenBuffers(1, &name);
        glBindBuffer(GL_SHADER_STORAGE_BUFFER, name);
        const GLsizeiptr bytes = GLsizeiptr(std::max<std::size_t>(v.size(), 1) * sizeof(T));
        if (bytes > capacity) capacity = std::max(bytes, capacity * 2);
        // new storage each time (orphaning): a draw still queued keeps reading the old
        glBufferData(GL_SHADER_STORAGE_BUFFER, capacity, nullptr, GL_STREAM_DRAW);
        if (!v.empty()) glBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, GLsizeiptr(v.size() * sizeof(T)), v.data());
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, binding, name);
    }
};

} // namespace

struct Renderer::Impl {
    std::unique_ptr<detail::Context> ctx;
    GLuint vao = 0, fbo = 0, colourTex = 0, idTex = 0, depthRb = 0;
    int W = 0, H = 0;
    bool idAttached = false;
    GLuint progPolygon = 0, progSprite = 0, progCell = 0, progLine = 0, progImage = 0, progPixel = 0;
    Ssbo ssbo[4];
    std::uint64_t drawIndex = 0;
    DrawStats* stats = nullptr;
    int maxLayers = 256, maxTexture = 4096;

    // --- Texture pools: 2D array textures of one size and channel count; a draw list's
    //     textures are uploaded into free layers once and kept while they are in use.
    struct Pool {
        GLuint tex = 0;
        int w = 0, h = 0, ch = 0, capacity = 0;
        std::vector<TexturePtr> slots;
        std::vector<std::uint64_t> lastUse;
    };
    std::deque<Pool> pools;
    struct Slot {
        int pool = -1, layer = -1;
    };
    std::unordered_map<const Texture*, Slot> slotOf;

    void uploadLayer(Pool& p, int layer, const Texture& t)
    {
        glBindTexture(GL_TEXTURE_2D_ARRAY, p.tex);
        glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
        glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, layer, t.width, t.height, 1, formatOf(t.channels), GL_FLOAT,
                        t.data.data());
    }
    void allocate(Pool& p, int capacity)
    {
        GLuint tex = 0;
        glGenTextures(1, &tex);
        glBindTexture(GL_TEXTURE_2D_ARRAY, tex);
        glTexStorage3D(GL_TEXTURE_2D_ARRAY, 1, internalOf(p.ch), p.w, p.h, capacity);
        glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        checkGl("allocating a texture array");
        if (p.tex) glDeleteTextures(1, &p.tex);
        p.tex = tex;
        p.capacity = capacity;
        p.slots.resize(std::size_t(capacity));
        p.lastUse.resize(std::size_t(capacity), 0);
        for (int i = 0; i < capacity; ++i)
            if (p.slots[std::size_t(i)]) uploadLayer(p, i, *p.slots[std::size_t(i)]);
    }
    /// The pool and layer holding texture i of the list (uploaded now if it is not there).
    Slot slot(const DrawList& d, int i)
    {
        const TexturePtr& t = d.textures[std::size_t(i)];
        auto it = slotOf.find(t.get());
        if (it != slotOf.end() && pools[std::size_t(it->second.pool)].slots[std::size_t(it->second.layer)] == t) {
            pools[std::size_t(it->second.pool)].lastUse[std::size_t(it->second.layer)] = drawIndex;
            return it->second;
        }
        if (t->width > maxTexture || t->height > maxTexture)
            throw ValueError("OpenGL back end: texture " + t->name + " of " + std::to_string(t->width) + "x" +
                             std::to_string(t->height) + " texels (expected at most " + std::to_string(maxTexture) +
                             " a side, GL_MAX_TEXTURE_SIZE)");
        int pi = -1;
        for (std::size_t k = 0; k < pools.size(); ++k)
            if (pools[k].w == t->width && pools[k].h == t->height && pools[k].ch == t->channels) pi = int(k);
        if (pi < 0) {
            pools.emplace_back();
            Pool& p = pools.back();
            p.w = t->width;
            p.h = t->height;
            p.ch = t->channels;
            allocate(p, 4);
            pi = int(pools.size()) - 1;
        }
        Pool& p = pools[std::size_t(pi)];
        int layer = -1;
        for (int k = 0; k < p.capacity && layer < 0; ++k)
            if (!p.slots[std::size_t(k)]) layer = k;
        for (int k = 0; k < p.capacity && layer < 0; ++k)
            if (p.lastUse[std::size_t(k)] + kKeepDraws < drawIndex) layer = k;
        if (layer < 0) {
            if (p.capacity * 2 > maxLayers)
                throw ValueError("OpenGL back end: more than " + std::to_string(maxLayers) + " textures of " +
                                 std::to_string(p.w) + "x" + std::to_string(p.h) +
                                 " in use at once (GL_MAX_ARRAY_TEXTURE_LAYERS)");
            layer = p.capacity;
            allocate(p, p.capacity * 2);
        }
        if (p.slots[std::size_t(layer)]) slotOf.erase(p.slots[std::size_t(layer)].get());
        p.slots[std::size_t(layer)] = t;
        p.lastUse[std::size_t(layer)] = drawIndex;
        uploadLayer(p, layer, *t);
        slotOf[t.get()] = {pi, layer};
        return {pi, layer};
    }
    /// The pool of each role (texture, second texture, modulation) bound to units 0, 1, 2.
    using Roles = std::array<int, kRoles>;
    void bindRoles(const Roles& roles)
    {
        for (int r = 0; r < kRoles; ++r)
            if (roles[std::size_t(r)] >= 0) {
                glActiveTexture(GLenum(GL_TEXTURE0 + r));
                glBindTexture(GL_TEXTURE_2D_ARRAY, pools[std::size_t(roles[std::size_t(r)])].tex);
            }
        glActiveTexture(GL_TEXTURE0);
    }

    // --- Sprite atlases: every (mask, modulation) pair of a layer combined as the CPU does
    //     (rasteriser.cpp's combine: coverage and modulation in one 2-channel texture, a
    //     one-texel border, 2x2 box-filtered levels), packed side by side into one RG32F
    //     texture, kept while the same pairs come back.
    struct Level {
        int W = 1, H = 1, ox = 0, oy = 0; // size without the border; origin in the atlas
    };
    struct Atlas {
        std::vector<std::pair<TexturePtr, TexturePtr>> pairs;
        std::vector<std::vector<Level>> levels; // per pair
        GLuint tex = 0;
        std::uint64_t lastUse = 0;
    };
    std::deque<Atlas> atlases;

    static std::vector<float> bordered(int W, int H, const std::vector<float>& plain)
    {
        std::vector<float> out(std::size_t(W + 2) * (H + 2) * 2);
        for (int pj = 0; pj < H + 2; ++pj)
            for (int pi = 0; pi < W + 2; ++pi) {
                const int i = std::clamp(pi - 1, 0, W - 1), j = std::clamp(pj - 1, 0, H - 1);
                for (int k = 0; k < 2; ++k)
                    out[(std::size_t(pj) * (W + 2) + pi) * 2 + k] = plain[(std::size_t(j) * W + i) * 2 + k];
            }
        return out;
    }
    /// The levels of one pair, each bordered (the CPU's combine, texel for texel).
    static std::vector<std::pair<Level, std::vector<float>>> combine(const TexturePtr& mask, const TexturePtr& mod)
    {
        std::vector<std::pair<Level, std::vector<float>>> out;
        int W = mask ? mask->width : 1, H = mask ? mask->height : 1;
        std::vector<float> plain(std::size_t(W) * H * 2);
        for (int j = 0; j < H; ++j)
            for (int i = 0; i < W; ++i) {
                float* o = &plain[(std::size_t(j) * W + i) * 2];
                o[0] = mask ? mask->data[(std::size_t(j) * W + i) * mask->channels] : 1.0f;
                o[1] = 1.0f;
                if (mod) sampleBilinear<false>(*mod, (i + 0.5) / W * mod->width, (j + 0.5) / H * mod->height, &o[1]);
            }
        out.push_back({Level{W, H, 0, 0}, bordered(W, H, plain)});
        while (W > 1 || H > 1) {
            const int w2 = std::max(1, W / 2), h2 = std::max(1, H / 2);
            std::vector<float> next(std::size_t(w2) * h2 * 2, 0.0f);
            for (int j = 0; j < h2; ++j)
                for (int i = 0; i < w2; ++i)
                    for (int k = 0; k < 2; ++k) {
                        float sum = 0;
                        int n = 0;
                        for (int dj = 0; dj < 2; ++dj)
                            for (int di = 0; di < 2; ++di) {
                                const int x = std::min(W - 1, 2 * i + di), y = std::min(H - 1, 2 * j + dj);
                                sum += plain[(std::size_t(y) * W + x) * 2 + k];
                                ++n;
                            }
                        next[(std::size_t(j) * w2 + i) * 2 + k] = sum / n;
                    }
            plain.swap(next);
            W = w2;
            H = h2;
            out.push_back({Level{W, H, 0, 0}, bordered(W, H, plain)});
        }
        return out;
    }
    const Atlas& atlas(const std::vector<std::pair<TexturePtr, TexturePtr>>& pairs)
    {
        for (auto& a : atlases)
            if (a.pairs == pairs) {
                a.lastUse = drawIndex;
                return a;
            }
        if (atlases.size() >= 8) { // the least recently used goes
            auto oldest = std::min_element(atlases.begin(), atlases.end(),
                                           [](const Atlas& a, const Atlas& b) { return a.lastUse < b.lastUse; });
            glDeleteTextures(1, &oldest->tex);
            atlases.erase(oldest);
        }
        Atlas a;
        a.pairs = pairs;
        a.lastUse = drawIndex;
        std::vector<std::vector<std::pair<Level, std::vector<float>>>> all;
        int AW = 0, AH = 1;
        for (const auto& [mask, mod] : pairs) {
            all.push_back(combine(mask, mod));
            int y = 0;
            std::vector<Level> ls;
            for (auto& [l, data] : all.back()) {
                l.ox = AW;
                l.oy = y;
                y += l.H + 2;
                ls.push_back(l);
            }
            AW += all.back().front().first.W + 2;
            AH = std::max(AH, y);
            a.levels.push_back(ls);
        }
        if (AW > maxTexture || AH > maxTexture)
            throw ValueError("OpenGL back end: the sprite layer's " + std::to_string(pairs.size()) +
                             " mask and modulation pairs need an atlas of " + std::to_string(AW) + "x" +
                             std::to_string(AH) + " texels (expected at most " + std::to_string(maxTexture) +
                             " a side, GL_MAX_TEXTURE_SIZE)");
        std::vector<float> texels(std::size_t(AW) * AH * 2, 0.0f);
        for (const auto& levels : all)
            for (const auto& [l, data] : levels)
                for (int j = 0; j < l.H + 2; ++j)
                    std::copy_n(&data[std::size_t(j) * (l.W + 2) * 2], (l.W + 2) * 2,
                                &texels[(std::size_t(l.oy + j) * AW + l.ox) * 2]);
        glGenTextures(1, &a.tex);
        glBindTexture(GL_TEXTURE_2D, a.tex);
        glTexStorage2D(GL_TEXTURE_2D, 1, GL_RG32F, AW, AH);
        glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
        glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, AW, AH, GL_RG, GL_FLOAT, texels.data());
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        checkGl("uploading a sprite atlas");
        atlases.push_back(std::move(a));
        return atlases.back();
    }

    // --- Pixel layers: three textures of the frame's size.
    GLuint pixelTex[3] = {0, 0, 0};
    int pixelW = 0, pixelH = 0;

    explicit Impl(const ContextOptions& o) : ctx(detail::createContext(o.platform))
    {
        glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &maxLayers);
        glGetIntegerv(GL_MAX_TEXTURE_SIZE, &maxTexture);
        GLint units = 0;
        glGetIntegerv(GL_MAX_TEXTURE_IMAGE_UNITS, &units);
        if (units < kPixelIdUnit + 1)
            throw ValueError("OpenGL back end: " + std::to_string(units) + " fragment texture units (expected at least " +
                             std::to_string(kPixelIdUnit + 1) + ")");
        const std::string common = detail::kCommon;
        const std::string plain = common + detail::kPixel + detail::kOutputs;
        const std::string frag = plain + detail::kSampling;
        progPolygon = program(common + detail::kPolygonVertex, frag + detail::kPolygonFragment, "polygon");
        progSprite = program(common + detail::kSpriteVertex, plain + detail::kSpriteFragment, "sprite");
        progCell = program(common + detail::kCellVertex, frag + detail::kCellFragment, "cell");
        progLine = program(common + detail::kLineVertex, plain + detail::kLineFragment, "line");
        progImage = program(common + detail::kFrameVertex, frag + detail::kImageFragment, "image");
        progPixel = program(common + detail::kFrameVertex, plain + detail::kPixelFragment, "pixel");
        for (GLuint p : {progPolygon, progCell, progImage}) {
            glUseProgram(p);
            const char* names[kRoles] = {"uTexA", "uTexB", "uTexM"};
            for (int r = 0; r < kRoles; ++r) glUniform1i(glGetUniformLocation(p, names[r]), r);
        }
        glUseProgram(progSprite);
        glUniform1i(glGetUniformLocation(progSprite, "uAtlas"), kAtlasUnit);
        glUseProgram(progPixel);
        glUniform1i(glGetUniformLocation(progPixel, "uColour"), kPixelColourUnit);
        glUniform1i(glGetUniformLocation(progPixel, "uOpacityTex"), kPixelOpacityUnit);
        glUniform1i(glGetUniformLocation(progPixel, "uIdTex"), kPixelIdUnit);
        glUseProgram(0);
        glGenVertexArrays(1, &vao);
        glBindVertexArray(vao);
        checkGl("setting up the shaders");
    }
    ~Impl()
    {
        try {
            ctx->makeCurrent();
        } catch (const Error&) {
            return; // the context is gone with its objects
        }
        for (GLuint p : {progPolygon, progSprite, progCell, progLine, progImage, progPixel}) glDeleteProgram(p);
        for (auto& s : ssbo)
            if (s.name) glDeleteBuffers(1, &s.name);
        for (auto& p : pools) glDeleteTextures(1, &p.tex);
        for (auto& a : atlases) glDeleteTextures(1, &a.tex);
        glDeleteTextures(3, pixelTex);
        if (fbo) glDeleteFramebuffers(1, &fbo);
        if (colourTex) glDeleteTextures(1, &colourTex);
        if (idTex) glDeleteTextures(1, &idTex);
        if (depthRb) glDeleteRenderbuffers(1, &depthRb);
        if (vao) glDeleteVertexArrays(1, &vao);
    }

    void framebuffer(int w, int h, bool withId)
    {
        if (w > maxTexture || h > maxTexture)
            throw ValueError("draw list of " + std::to_string(w) + "x" + std::to_string(h) +
                             " pixels (expected at most " + std::to_string(maxTexture) +
                             " a side for the OpenGL back end, GL_MAX_TEXTURE_SIZE)");
        if (!fbo) glGenFramebuffers(1, &fbo);
        glBindFramebuffer(GL_FRAMEBUFFER, fbo);
        if (w != W || h != H || !colourTex) {
            for (GLuint* t : {&colourTex, &idTex})
                if (*t) {
                    glDeleteTextures(1, t);
                    *t = 0;
                }
            if (depthRb) glDeleteRenderbuffers(1, &depthRb);
            glGenTextures(1, &colourTex);
            glBindTexture(GL_TEXTURE_2D, colourTex);
            glTexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA32F, w, h);
            glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
            glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
            glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, colourTex, 0);
            glGenRenderbuffers(1, &depthRb);
            glBindRenderbuffer(GL_RENDERBUFFER, depthRb);
            glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, w, h);
            glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depthRb);
            W = w;
            H = h;
            idAttached = false;
        }
        if (withId && !idTex) {
            glGenTextures(1, &idTex);
            glBindTexture(GL_TEXTURE_2D, idTex);
            glTexStorage2D(GL_TEXTURE_2D, 1, GL_R32F, w, h);
            glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
            glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        }
        if (withId != idAttached) {
            glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, withId ? idTex : 0, 0);
            idAttached = withId;
        }
        const GLenum bufs[2] = {GL_COLOR_ATTACHMENT0, withId ? GLenum(GL_COLOR_ATTACHMENT1) : GLenum(GL_NONE)};
        glDrawBuffers(2, bufs);
        const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
        if (status != GL_FRAMEBUFFER_COMPLETE)
            throw ValueError("OpenGL back end: an RGBA32F framebuffer of " + std::to_string(w) + "x" + std::to_string(h) +
                             " is not complete (status " + std::to_string(status) + ")");
        glViewport(0, 0, w, h);
        checkGl("making the framebuffer");
    }

    void blending()
    {
        glEnable(GL_BLEND);
        glBlendFuncSeparatei(0, GL_ONE, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
        glBlendFunci(1, GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
        glDisable(GL_DEPTH_TEST);
    }
    void use(GLuint prog)
    {
        glUseProgram(prog);
        glUniform2i(glGetUniformLocation(prog, "uSize"), W, H);
    }
    void drawQuads(GLsizei instances)
    {
        if (instances <= 0) return;
        glDrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, instances);
        if (stats) ++stats->drawCalls;
    }
    /// Clamps a pixel rectangle to the frame; false when it is empty.
    bool clampRect(int& x0, int& y0, int& x1, int& y1) const
    {
        x0 = std::max(x0, 0);
        y0 = std::max(y0, 0);
        x1 = std::min(x1, W);
        y1 = std::min(y1, H);
        return x1 > x0 && y1 > y0;
    }

    // --- Layers ---------------------------------------------------------------------------

    void image(const DrawList& d, const ImageLayer& l)
    {
        if (!checkedTexture(d, l.texture, 3, "image layer")) return;
        const Slot s = slot(d, l.texture);
        bindRoles({s.pool, -1, -1});
        use(progImage);
        glUniform1i(glGetUniformLocation(progImage, "uLayer"), s.layer);
        glUniform1f(glGetUniformLocation(progImage, "uOpacity"), l.opacity);
        drawQuads(1);
    }

    void pixels(const PixelLayer& l)
    {
        const std::size_t n = std::size_t(W) * H;
        if (l.colour.size() != n || (!l.opacity.empty() && l.opacity.size() != n) || (!l.id.empty() && l.id.size() != n))
            throw ValueError("pixel layer of " + std::to_string(l.colour.size()) + " colours, " +
                             std::to_string(l.opacity.size()) + " opacities and " + std::to_string(l.id.size()) +
                             " ids for a " + std::to_string(W) + "x" + std::to_string(H) + " frame (expected " +
                             std::to_string(n) + " of each, or none of the last two)");
        if (pixelW != W || pixelH != H || !pixelTex[0]) {
            glDeleteTextures(3, pixelTex);
            glGenTextures(3, pixelTex);
            const GLenum fmt[3] = {GL_RGB32F, GL_R32F, GL_R32UI};
            for (int k = 0; k < 3; ++k) {
                glBindTexture(GL_TEXTURE_2D, pixelTex[k]);
                glTexStorage2D(GL_TEXTURE_2D, 1, fmt[k], W, H);
                glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
                glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
            }
            pixelW = W;
            pixelH = H;
        }
        glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
        glActiveTexture(GL_TEXTURE0 + kPixelColourUnit);
        glBindTexture(GL_TEXTURE_2D, pixelTex[0]);
        glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, W, H, GL_RGB, GL_FLOAT, l.colour.data());
        glActiveTexture(GL_TEXTURE0 + kPixelOpacityUnit);
        glBindTexture(GL_TEXTURE_2D, pixelTex[1]);
        if (!l.opacity.empty()) glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, W, H, GL_RED, GL_FLOAT, l.opacity.data());
        glActiveTexture(GL_TEXTURE0 + kPixelIdUnit);
        glBindTexture(GL_TEXTURE_2D, pixelTex[2]);
        if (!l.id.empty()) glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, W, H, GL_RED_INTEGER, GL_UNSIGNED_INT, l.id.data());
        glActiveTexture(GL_TEXTURE0);
        use(progPixel);
        glUniform1i(glGetUniformLocation(progPixel, "uHasOpacity"), !l.opacity.empty());
        glUniform1i(glGetUniformLocation(progPixel, "uHasId"), !l.id.empty());
        drawQuads(1);
    }

    std::vector<int> polyI;
    std::vector<double> polyD, planeD;
    std::vector<float> polyF;

    void polygons(const DrawList& d, const PolygonLayer& l)
    {
        const std::size_t n = l.polygons.size();
        // the CPU's checks, in its order, before anything is drawn
        std::vector<std::array<int, 3>> texIdx(n);
        for (std::size_t i = 0; i < n; ++i) {
            const auto& p = l.polygons[i];
            checkedTexture(d, p.texture, 3, "polygon");
            const bool two = p.texture >= 0 && p.mix > 0;
            if (two) checkedTexture(d, p.texture2, 3, "polygon second texture");
            checkedTexture(d, p.modulate.texture, 1, "polygon modulation");
            texIdx[i] = {p.texture, two ? p.texture2 : -1, p.modulate.texture};
        }
        polyI.clear();
        polyD.clear();
        polyF.clear();
        planeD.clear();
        // batches: runs of polygons whose textures of each role share a pool
        struct Batch {
            int first = 0, count = 0;
            Roles roles{-1, -1, -1};
        };
        std::vector<Batch> batches(1);
        int drawn = 0;
        for (std::size_t i = 0; i < n; ++i) {
            const auto& p = l.polygons[i];
            if (p.vertices.empty()) continue;
            double bx0 = 1e300, by0 = 1e300, bx1 = -1e300, by1 = -1e300;
            for (const auto& v : p.vertices) {
                bx0 = std::min(bx0, v[0]);
                by0 = std::min(by0, v[1]);
                bx1 = std::max(bx1, v[0]);
                by1 = std::max(by1, v[1]);
            }
            // pixel centres in [bx0 - 1, bx1 + 1], as the CPU scans; the half-planes decide
            int x0 = pxFloor(bx0 - 1), x1 = pxCeil(bx1 + 1), y0 = pxFloor(by0 - 1), y1 = pxCeil(by1 + 1);
            if (!clampRect(x0, y0, x1, y1)) continue;
            Slot s[3];
            for (int k = 0; k < 3; ++k)
                if (texIdx[i][k] >= 0) s[k] = slot(d, texIdx[i][k]);
            int has[3] = {-1, -1, -1};
            bool conflict = false;
            for (int k = 0; k < 3; ++k)
                if (texIdx[i][k] >= 0) {
                    has[k] = 1;
                    const int cur = batches.back().roles[std::size_t(k)];
                    conflict = conflict || (cur >= 0 && cur != s[k].pool);
                }
            if (conflict) batches.push_back({drawn, 0, {-1, -1, -1}});
            for (int k = 0; k < 3; ++k)
                if (has[k] > 0) batches.back().roles[std::size_t(k)] = s[k].pool;
            const int first = int(planeD.size() / 4);
            for (const auto& h : p.planes) {
                planeD.push_back(h.a);
                planeD.push_back(h.b);
                planeD.push_back(h.c);
                planeD.push_back(h.inclusive ? 1.0 : 0.0);
            }
            polyI.insert(polyI.end(), {x0, y0, x1, y1, first, int(p.planes.size()), has[0], s[0].layer, has[1],
                                       s[1].layer, has[2], s[2].layer});
            polyD.insert(polyD.end(), p.texel.begin(), p.texel.end());
            polyD.insert(polyD.end(), p.modTexel.begin(), p.modTexel.end());
            polyF.insert(polyF.end(), {p.colour[0], p.colour[1], p.colour[2], p.opacity, p.mix, p.saturation,
                                       p.modulate.strength, float(p.id)});
            ++batches.back().count;
            ++drawn;
        }
        if (drawn == 0) return;
        ssbo[0].upload(polyI, 0);
        ssbo[1].upload(polyD, 1);
        ssbo[2].upload(polyF, 2);
        ssbo[3].upload(planeD, 3);
        use(progPolygon);
        const GLint first = glGetUniformLocation(progPolygon, "uFirst");
        for (const auto& b : batches) {
            if (b.count == 0) continue;
            bindRoles(b.roles);
            glUniform1i(first, b.first);
            drawQuads(b.count);
        }
    }

    void lines(const LineLayer& l)
    {
        std::vector<int> li;
        std::vector<double> ld;
        std::vector<float> lf;
        for (const Line& s : l.lines) {
            const double h = s.width / 2.0;
            double dx = double(s.x1) - s.x0, dy = double(s.y1) - s.y0;
            const double len = std::hypot(dx, dy);
            if (len > 0) {
                dx /= len;
                dy /= len;
            } else {
                dx = 1;
                dy = 0;
            }
            int x0 = pxFloor(std::min(s.x0, s.x1) - h - 1), x1 = pxCeil(std::max(s.x0, s.x1) + h + 1);
            int y0 = pxFloor(std::min(s.y0, s.y1) - h - 1), y1 = pxCeil(std::max(s.y0, s.y1) + h + 1);
            if (!clampRect(x0, y0, x1, y1)) continue;
            li.insert(li.end(), {x0, y0, x1, y1});
            ld.insert(ld.end(), {double(s.x0), double(s.y0), dx, dy, len, h, 0.0, 0.0});
            lf.insert(lf.end(), {s.colour[0], s.colour[1], s.colour[2], s.opacity});
        }
        if (li.empty()) return;
        ssbo[0].upload(li, 0);
        ssbo[1].upload(ld, 1);
        ssbo[2].upload(lf, 2);
        use(progLine);
        drawQuads(GLsizei(li.size() / 4));
    }

    void sprites(const DrawList& d, const SpriteLayer& l)
    {
        std::vector<char> checked(d.textures.size(), 0);
        auto check = [&](int t, const char* what) {
            if (t < 0) return;
            if (t >= int(checked.size()) || !checked[std::size_t(t)]) {
                checkedTexture(d, t, 1, what);
                checked[std::size_t(t)] = 1;
            }
        };
        std::vector<std::pair<int, int>> keys;
        std::vector<int> pairOf(l.sprites.size());
        for (std::size_t i = 0; i < l.sprites.size(); ++i) {
            const Sprite& s = l.sprites[i];
            check(s.mask, "sprite mask");
            check(s.modulate.texture, "sprite modulation");
            const std::pair<int, int> key{s.mask, s.modulate.texture};
            std::size_t k = 0;
            while (k < keys.size() && keys[k] != key) ++k;
            if (k == keys.size()) keys.push_back(key);
            pairOf[i] = int(k);
        }
        if (l.sprites.empty()) return;
        std::vector<std::pair<TexturePtr, TexturePtr>> pairs;
        for (const auto& [m, t] : keys)
            pairs.push_back({m >= 0 ? d.textures[std::size_t(m)] : nullptr, t >= 0 ? d.textures[std::size_t(t)] : nullptr});
        const Atlas& a = atlas(pairs);
        std::vector<int> si;
        std::vector<float> sf;
        si.reserve(l.sprites.size() * 4);
        sf.reserve(l.sprites.size() * 24);
        for (std::size_t i = 0; i < l.sprites.size(); ++i) {
            const Sprite& s = l.sprites[i];
            // the rasteriser's per-stroke set-up, in the same float arithmetic
            const float det = s.ux * s.vy - s.vx * s.uy;
            if (!(std::abs(det) > 1e-12f)) continue;
            const float i00 = s.vy / det, i01 = -s.vx / det, i10 = -s.uy / det, i11 = s.ux / det;
            const float ex = std::abs(s.ux) + std::abs(s.vx), ey = std::abs(s.uy) + std::abs(s.vy);
            int y0 = pxFloor(s.cy - ey), y1 = pxCeil(s.cy + ey);
            int x0 = pxFloor(s.cx - ex) - 1, x1 = pxCeil(s.cx + ex) + 1;
            if (!clampRect(x0, y0, x1, y1)) continue;
            const auto& levels = a.levels[std::size_t(pairOf[i])];
            const float lu = std::hypot(s.ux, s.uy), lv = std::hypot(s.vx, s.vy);
            float ratio = std::min(levels[0].W / (2 * lu + 1e-6f), levels[0].H / (2 * lv + 1e-6f));
            std::size_t li = 0;
            while (ratio >= 2 && li + 1 < levels.size()) {
                ratio *= 0.5f;
                ++li;
            }
            const Level& lev = levels[li];
            const float su = 0.5f * lev.W, sv = 0.5f * lev.H;
            const float strength = s.modulate.texture >= 0 ? s.modulate.strength : 0.0f;
            const float r00 = i00 != 0 ? 1 / i00 : 0, r10 = i10 != 0 ? 1 / i10 : 0;
            // the quad: sides a pixel outside the stroke's (distance |det| / |v| from the
            // centre to the sides along v, |det| / |u| to those along u)
            const double ad = std::abs(double(det)), ku = 1 + std::hypot(s.vx, s.vy) / ad, kv = 1 + std::hypot(s.ux, s.uy) / ad;
            si.insert(si.end(), {y0, y1, lev.ox, lev.oy});
            sf.insert(sf.end(), {s.cx, s.cy, i00, i01, i10, i11, r00, r10, su, sv, i00 * su, i10 * sv, s.opacity,
                                 strength, s.colour[0], s.colour[1], s.colour[2], float(s.id), float(s.ux * ku),
                                 float(s.uy * ku), float(s.vx * kv), float(s.vy * kv), 0.0f, 0.0f});
        }
        if (si.empty()) return;
        ssbo[0].upload(si, 0);
        ssbo[1].upload(sf, 1);
        glActiveTexture(GL_TEXTURE0 + kAtlasUnit);
        glBindTexture(GL_TEXTURE_2D, a.tex);
        glActiveTexture(GL_TEXTURE0);
        use(progSprite);
        drawQuads(GLsizei(si.size() / 4));
    }

    void cells(const DrawList& d, const CellLayer& l)
    {
        const auto& cs = l.cells;
        if (cs.empty()) return;
        const Texture* mod = checkedTexture(d, l.modulate.texture, 1, "cell modulation");
        const double R = l.radius > 0 ? l.radius : std::numeric_limits<double>::infinity();
        const int T = kCellTile, tilesX = (W + T - 1) / T, tilesY = (H + T - 1) / T;
        // The cells binned by the tiles their segment's box meets (clamped to the frame's).
        std::vector<std::vector<std::uint32_t>> grid(std::size_t(tilesX) * tilesY);
        for (std::uint32_t i = 0; i < cs.size(); ++i) {
            const Cell& c = cs[i];
            const double x0 = std::min(c.ax, c.bx), x1 = std::max(c.ax, c.bx), y0 = std::min(c.ay, c.by), y1 = std::max(c.ay, c.by);
            const int a = std::clamp(pxFloor(x0 / T), 0, tilesX - 1), b = std::clamp(pxFloor(x1 / T), 0, tilesX - 1);
            const int e = std::clamp(pxFloor(y0 / T), 0, tilesY - 1), f = std::clamp(pxFloor(y1 / T), 0, tilesY - 1);
            for (int ty = e; ty <= f; ++ty)
                for (int tx = a; tx <= b; ++tx) grid[std::size_t(ty) * tilesX + tx].push_back(i);
        }
        // Per tile, the cells that can be nearest to one of its pixels (the CPU's search: rings
        // of tiles outwards until no unseen cell can beat the bound), as (cell, tile) pairs.
        std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
        std::vector<std::uint32_t> seen;
        double maxBound = 0;
        const double maxRing = std::max(tilesX, tilesY) + 1;
        for (int tile = 0; tile < tilesX * tilesY; ++tile) {
            const int tx = tile % tilesX, ty = tile / tilesX;
            const int x0 = tx * T, y0 = ty * T, x1 = std::min(W, x0 + T), y1 = std::min(H, y0 + T);
            const double tcx = 0.5 * (x0 + x1), tcy = 0.5 * (y0 + y1);
            const double rt = std::hypot(0.5 * (x1 - x0 - 1), 0.5 * (y1 - y0 - 1));
            seen.clear();
            double bound = R;
            for (int k = 0; k <= maxRing; ++k) {
                if ((k - 1) * double(T) > bound) break;
                for (int by = ty - k; by <= ty + k; ++by) {
                    if (by < 0 || by >= tilesY) continue;
                    const bool edgeRow = by == ty - k || by == ty + k;
                    for (int bx = tx - k; bx <= tx + k; bx += (edgeRow ? 1 : 2 * k)) {
                        if (bx >= 0 && bx < tilesX)
                            for (std::uint32_t i : grid[std::size_t(by) * tilesX + bx]) {
                                seen.push_back(i);
                                bound = std::min(bound, (pointSegD(cs[i], tcx, tcy) + rt) * (1 + 1e-5) + 1e-3);
                            }
                        if (k == 0) break;
                    }
                }
            }
            std::sort(seen.begin(), seen.end());
            seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
            if (std::isfinite(bound)) maxBound = std::max(maxBound, bound);
            for (std::uint32_t i : seen)
                if (pointSegD(cs[i], tcx, tcy) - rt <= bound) pairs.push_back({i, std::uint32_t(tile)});
        }
        std::sort(pairs.begin(), pairs.end()); // by cell: equal depths keep the lower index
        // one quad per run of a cell's tiles along a row of tiles: (cell, first tile, count)
        std::vector<int> pi;
        pi.reserve(pairs.size());
        for (std::size_t k = 0; k < pairs.size();) {
            std::size_t e = k + 1;
            while (e < pairs.size() && pairs[e].first == pairs[k].first && pairs[e].second == pairs[e - 1].second + 1 &&
                   pairs[e].second % std::uint32_t(tilesX) != 0)
                ++e;
            pi.insert(pi.end(), {int(pairs[k].first), int(pairs[k].second), int(e - k)});
            k = e;
        }
        std::vector<double> cd(cs.size() * 8);
        std::vector<float> cf(cs.size() * 4);
        for (std::size_t i = 0; i < cs.size(); ++i) {
            const Cell& c = cs[i];
            const double dx = double(c.bx) - c.ax, dy = double(c.by) - c.ay, L2 = dx * dx + dy * dy;
            double* o = &cd[i * 8];
            o[0] = c.ax;
            o[1] = c.ay;
            o[2] = dx;
            o[3] = dy;
            o[4] = L2 > 0 ? 1 / L2 : 0.0;
            o[5] = 0.5 * (c.ax + c.bx);
            o[6] = 0.5 * (c.ay + c.by);
            cf[i * 4 + 0] = c.colour[0];
            cf[i * 4 + 1] = c.colour[1];
            cf[i * 4 + 2] = c.colour[2];
            cf[i * 4 + 3] = float(c.id);
        }
        if (stats) stats->cellInstances += std::int64_t(pi.size() / 3);
        if (pairs.empty()) return;
        ssbo[0].upload(pi, 0);
        ssbo[1].upload(cd, 1);
        ssbo[2].upload(cf, 2);
        Slot ms;
        if (mod) {
            ms = slot(d, l.modulate.texture);
            bindRoles({-1, -1, ms.pool});
        }
        use(progCell);
        glUniform1i(glGetUniformLocation(progCell, "uTile"), T);
        glUniform1i(glGetUniformLocation(progCell, "uTilesX"), tilesX);
        glUniform1d(glGetUniformLocation(progCell, "uR2"), l.radius > 0 ? l.radius * l.radius : 1e300);
        glUniform1d(glGetUniformLocation(progCell, "uDepthScale"), 0.5 / std::max(1.0, maxBound * maxBound));
        glUniform1d(glGetUniformLocation(progCell, "uModScale"), l.modScale);
        glUniform1i(glGetUniformLocation(progCell, "uModLayer"), ms.layer);
        glUniform1f(glGetUniformLocation(progCell, "uStrength"), l.modulate.strength);
        // opaque: the nearest cell's fragment replaces the pixel, through the depth test
        glDisable(GL_BLEND);
        glEnable(GL_DEPTH_TEST);
        glDepthFunc(GL_LESS);
        glDepthMask(GL_TRUE);
        const GLfloat one = 1.0f;
        glClearBufferfv(GL_DEPTH, 0, &one);
        drawQuads(GLsizei(pi.size() / 3));
        blending();
    }

    void render(const DrawList& d, const DrawOptions& o)
    {
        if (d.width <= 0 || d.height <= 0)
            throw ValueError("draw list of " + std::to_string(d.width) + "x" + std::to_string(d.height) +
                             " pixels (expected a positive size)");
        ctx->makeCurrent();
        ++drawIndex;
        glGetError(); // clear anything earlier
        framebuffer(d.width, d.height, o.idChannel);
        glBindVertexArray(vao);
        const float a = d.backgroundAlpha;
        const GLfloat bg[4] = {d.background[0] * a, d.background[1] * a, d.background[2] * a, a};
        glClearBufferfv(GL_COLOR, 0, bg);
        if (o.idChannel) {
            const GLfloat zero[4] = {0, 0, 0, 0};
            glClearBufferfv(GL_COLOR, 1, zero);
        }
        blending();
        const auto t0 = Clock::now();
        for (const auto& layer : d.layers)
            std::visit(
                [&](const auto& l) {
                    using L = std::decay_t<decltype(l)>;
                    if constexpr (std::is_same_v<L, ImageLayer>) image(d, l);
                    else if constexpr (std::is_same_v<L, PolygonLayer>) polygons(d, l);
                    else if constexpr (std::is_same_v<L, CellLayer>) cells(d, l);
                    else if constexpr (std::is_same_v<L, SpriteLayer>) sprites(d, l);
                    else if constexpr (std::is_same_v<L, PixelLayer>) pixels(l);
                    else lines(l);
                },
                layer);
        if (stats) stats->uploadMs = msSince(t0);
        checkGl("drawing");
    }

    std::vector<float> readback;
    void read(Image& out, bool withId)
    {
        std::vector<std::string> ch = {"R", "G", "B", "A"};
        if (withId) ch.push_back("id");
        if (out.width != W || out.height != H || out.channels != ch) out = Image(W, H, ch);
        const int nc = out.numChannels();
        glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo);
        glPixelStorei(GL_PACK_ALIGNMENT, 4);
        readback.resize(std::size_t(W) * H * 4);
        glReadBuffer(GL_COLOR_ATTACHMENT0);
        glReadPixels(0, 0, W, H, GL_RGBA, GL_FLOAT, readback.data());
        for (int y = 0; y < H; ++y) {
            const float* src = &readback[std::size_t(H - 1 - y) * W * 4];
            float* dst = &out.data[std::size_t(y) * W * nc];
            if (nc == 4) std::copy_n(src, std::size_t(W) * 4, dst);
            else
                for (int x = 0; x < W; ++x) std::copy_n(src + x * 4, 4, dst + x * nc);
        }
        if (withId) {
            glReadBuffer(GL_COLOR_ATTACHMENT1);
            glReadPixels(0, 0, W, H, GL_RED, GL_FLOAT, readback.data());
            for (int y = 0; y < H; ++y) {
                const float* src = &readback[std::size_t(H - 1 - y) * W];
                float* dst = &out.data[std::size_t(y) * W * nc];
                for (int x = 0; x < W; ++x) dst[x * nc + 4] = src[x];
            }
        }
        glReadBuffer(GL_COLOR_ATTACHMENT0);
        checkGl("reading the framebuffer back");
    }
};

Renderer::Renderer(const ContextOptions& o) : mImpl(std::make_unique<Impl>(o)) {}
Renderer::~Renderer() = default;

void Renderer::render(const DrawList& d, const DrawOptions& o, DrawStats* stats)
{
    if (stats) *stats = {};
    mImpl->stats = stats;
    struct Reset {
        Impl& m;
        ~Reset() { m.stats = nullptr; }
    } reset{*mImpl};
    mImpl->render(d, o);
    const auto t0 = Clock::now();
    glFinish();
    if (stats) stats->drawMs = msSince(t0);
}

void Renderer::draw(const DrawList& d, Image& out, const DrawOptions& o, DrawStats* stats)
{
    render(d, o, stats);
    const auto t0 = Clock::now();
    mImpl->read(out, o.idChannel);
    if (stats) stats->readMs = msSince(t0);
}

const std::string& Renderer::description() const { return mImpl->ctx->description(); }
void Renderer::makeCurrent() { mImpl->ctx->makeCurrent(); }
unsigned Renderer::colourTexture() const { return mImpl->colourTex; }

} // namespace cubist::gl
