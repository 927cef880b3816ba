// The viewer's model: plane, clock, style, parameters, keys and cutting lines, and the
// rendering of the current plane. No VTK here.
#include <cubist/viewer/model.h>

#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/json.h>
#include <cubist/core/text.h>
#include <cubist/gl/renderer.h>
#include <cubist/pipeline/compose.h>
#include <cubist/pipeline/player.h>
#include <cubist/pipeline/sweep.h>
#include <cubist/style/styles.h>
#include <cubist/volume/io.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <condition_variable>
#include <future>
#include <optional>
#include <functional>
#include <mutex>
#include <thread>
#include <type_traits>
#include <variant>
#include <chrono>
#include <cmath>
#include <filesystem>

namespace cubist::viewer {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0)
{
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// Runs jobs one at a time on a thread of its own, the caller waiting for each.
class Worker {
public:
    Worker() : mThread([this] { loop(); }) {}
    ~Worker()
    {
        {
            std::lock_guard<std::mutex> l(mMutex);
            mStop = true;
        }
        mCv.notify_all();
        mThread.join();
    }
    /// Runs `job` there and returns when it is done, rethrowing what it threw.
    void run(std::function<void()> job)
    {
        std::packaged_task<void()> task(std::move(job));
        auto done = task.get_future();
        {
            std::lock_guard<std::mutex> l(mMutex);
            mJob = [&task] { task(); };
        }
        mCv.notify_all();
        done.get(); // rethrows what the job threw
    }

private:
    void loop()
    {
        std::unique_lock<std::mutex> l(mMutex);
        for (;;) {
            mCv.wait(l, [&] { return mStop || mJob; });
            if (mJob) {
                auto job = std::move(mJob);
                mJob = nullptr;
                l.unlock();
                job();
                l.lock();
            } else if (mStop) {
                return;
            }
        }
    }
    std::mutex mMutex;
    std::condition_variable mCv;
    std::function<void()> mJob;
    bool mStop = false;
    std::thread mThread;
};

/// The OpenGL back end on a thread of its own: its EGL context is never current on the
/// window's thread, where VTK's GLX context is.
class GlBackend final : public pipeline::Backend {
public:
    GlBackend()
    {
        mThread.run([this] { mRenderer = std::make_unique<gl::Renderer>(); });
    }
    ~GlBackend() override
    {
        mThread.run([this] { mRenderer.reset(); });
    }
    void draw(const draw::DrawList& d, Image& out) override
    {
        mThread.run([&] { mRenderer->draw(d, out); });
    }
    const std::string& description() const { return mRenderer->description(); }

private:
    Worker mThread;
    std::unique_ptr<gl::Renderer> mRenderer;
};

void writeText(const std::string& path, const std::string& text)
{
    AtomicFile f(path);
    f.writeBytes(text.data(), text.size());
    f.commit();
}

/// A file the viewer reads must be there before any window or work: IoError naming it.
void checkReadable(const std::string& path, const std::string& what)
{
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
        throw IoError(printable(path) + ": " + what + " not found (expected a readable file)");
}

nlohmann::json* lookup(nlohmann::json& j, const std::string& key)
{
    nlohmann::json* at = &j;
    for (const auto& part : split(key, '.')) {
        if (!at->is_object() || !at->contains(part)) return nullptr;
        at = &(*at)[part];
    }
    return at;
}

Vec3 normalised(Vec3 v)
{
    const double l = length(v);
    return l > 0 ? (1.0 / l) * v : Vec3{0, 0, 1};
}

const std::vector<style::StyleKind> kCycle = {style::StyleKind::Paint, style::StyleKind::Voronoi,
                                              style::StyleKind::Shards, style::StyleKind::Mosaic,
                                              style::StyleKind::Tiles, style::StyleKind::Slice};

} // namespace

struct ViewerModel::BackendHolder {
    std::unique_ptr<pipeline::Backend> backend;
};

struct ViewerModel::Spec {
    style::StyleParams params;
    std::vector<solids::CuttingSurface> lines; ///< shards: the lines being edited (empty: the scene's)
    std::uint64_t version = 0;
};

ViewerModel::Spec ViewerModel::spec() const { return Spec{mParams, mLines, mVersion}; }

/// The scenes (built per style when first shown, kept) and the style made from one: used by
/// one thread at a time (the window's before there is a render thread, or while it is idle;
/// else the render thread). The window's thread reads the scenes under `mutex` only.
struct ViewerModel::Styles {
    ViewerOptions opt;
    pipeline::SceneRequest first; ///< the first style's request: --solids, --recipe
    style::StyleKind firstKind = style::StyleKind::Paint;
    bool firstBuilt = false;
    struct Entry {
        std::shared_ptr<pipeline::SceneData> data;
        std::string linesFile; ///< shards: the lines file it was built from
        int kdDepth = 0;       ///< tiles: the kd-tree's depth
    };
    mutable std::mutex mutex; ///< guards `scenes` (the window reads them)
    std::map<style::StyleKind, Entry> scenes;
    std::shared_ptr<style::Style> style; ///< made from `made` at `version`
    std::shared_ptr<pipeline::SceneData> styleScene; ///< keeps what the style points to
    style::StyleParams made;
    std::uint64_t version = 0;

    /// The style's scene, built the first time (or again for shards when its lines file
    /// changed). Throws what buildScene throws.
    std::shared_ptr<pipeline::SceneData> scene(const style::StyleParams& p0, const pipeline::StageProgress& progress = {})
    {
        const auto k = p0.style;
        {
            std::lock_guard<std::mutex> l(mutex);
            const auto it = scenes.find(k);
            if (it != scenes.end() && (k != style::StyleKind::Shards || it->second.linesFile == p0.shards.lines))
                return it->second.data;
        }
        pipeline::SceneRequest req;
        // precomputed solids and the recipe serve the style they were given for; the others
        // build their own
        if (!firstBuilt && k == firstKind) req = first;
        req.input = opt.input;
        req.sweep = pipeline::parseSweepAxis(opt.sweep, "--sweep");
        Entry e;
        e.data = pipeline::buildScene(p0, req, progress);
        e.linesFile = p0.shards.lines;
        e.kdDepth = req.kdTree ? req.kdTree->depth : pipeline::defaultRecipe(e.data->params).kdTree.depth;
        firstBuilt = true;
        std::lock_guard<std::mutex> l(mutex);
        scenes[k] = e;
        return e.data;
    }

    /// The style of `s`, made unless made at its version already. Throws what buildScene and
    /// makeStyle throw; the style made before stays then.
    const std::shared_ptr<style::Style>& make(const Spec& s)
    {
        if (style && s.version == version) return style;
        auto data = scene(s.params);
        style::StyleParams p = s.params;
        // rings shrunk to a short clip, as the scene was built
        if (p.style == style::StyleKind::Shards) p.shards.ring = data->params.shards.ring;
        if (p.style == style::StyleKind::Mosaic) p.mosaic.ring = data->params.mosaic.ring;
        style::Scene sc = data->scene; // pointers into `data`; the edited lines replace the file's
        if (p.style == style::StyleKind::Shards && !s.lines.empty()) sc.lines = s.lines;
        auto made1 = std::shared_ptr<style::Style>(style::makeStyle(p, sc));
        style = std::move(made1);
        styleScene = std::move(data);
        made = p;
        version = s.version;
        return style;
    }
};

/// The render thread: one request pending at most (a newer one replaces it), one in flight,
/// the newest finished frame (or failure) kept for the window's thread to take.
struct ViewerModel::Async {
    struct Job {
        volume::SliceGeometry plane;
        double T = 0;
        Spec spec;
        std::optional<Spec> specB; ///< the second input's (ViewerOptions::with)
        Clock::time_point asked;
    };
    struct Done {
        Image image;
        volume::SliceGeometry plane;
        FrameTimes times;
        Clock::time_point asked;
        std::string error;            ///< not empty: the request failed
        std::uint64_t version = 0;    ///< of the request's spec
        style::StyleParams made;      ///< what the style in effect was made from (after the request)
        bool made1 = false;           ///< a style was made at all
    };
    Styles& styles;
    Styles* stylesB = nullptr; ///< the second input's, or null
    std::optional<pipeline::ComposeOptions> compose;
    std::string withName; ///< names the second input in a compose error
    pipeline::Backend& backend;
    double showEveryMs;
    std::mutex mutex;
    std::condition_variable cv;
    std::optional<Job> pending;
    std::optional<Done> done;
    bool busy = false, stop = false;
    AsyncStats stats;
    Clock::time_point lastFinished = Clock::now();
    std::function<void()> hook;
    draw::DrawList list, listB;
    Image imageA, imageB;
    std::thread thread;

    Async(Styles& s, Styles* sB, std::optional<pipeline::ComposeOptions> c, std::string with, pipeline::Backend& b, double every)
        : styles(s), stylesB(sB), compose(c), withName(std::move(with)), backend(b), showEveryMs(every),
          thread([this] { loop(); })
    {
    }
    ~Async()
    {
        {
            std::lock_guard<std::mutex> l(mutex);
            stop = true;
        }
        cv.notify_all();
        thread.join();
    }
    void request(Job j)
    {
        {
            std::lock_guard<std::mutex> l(mutex);
            ++stats.requested;
            if (pending) ++stats.dropped; // never started: stale
            pending = std::move(j);
        }
        cv.notify_all();
    }
    void waitIdle()
    {
        std::unique_lock<std::mutex> l(mutex);
        cv.wait(l, [&] { return !pending && !busy; });
    }
    /// Between two stages of the request in flight: true (and counted) when a newer request
    /// makes it stale and a frame was finished recently enough to abandon this one.
    bool abandon()
    {
        std::lock_guard<std::mutex> l(mutex);
        if (!pending || stop) return stop;
        if (!(msSince(lastFinished) < showEveryMs)) return false;
        ++stats.cancelled;
        return true;
    }
    void loop()
    {
        std::unique_lock<std::mutex> l(mutex);
        for (;;) {
            cv.wait(l, [&] { return stop || pending; });
            if (stop) return;
            Job job = std::move(*pending);
            pending.reset();
            busy = true;
            const auto h = hook;
            l.unlock();
            if (h) h();
            std::optional<Done> d = work(job);
            l.lock();
            if (d) {
                if (d->error.empty()) ++stats.drawn;
                else ++stats.failed;
                lastFinished = Clock::now();
                done = std::move(d);
            }
            busy = false;
            cv.notify_all();
        }
    }
    /// The request's style (made here when it changed), its draw list, the back end: nothing
    /// when abandoned as stale between two of them.
    std::optional<Done> work(const Job& job)
    {
        Done d;
        d.plane = job.plane;
        d.asked = job.asked;
        d.version = job.spec.version;
        try {
            if (abandon()) return std::nullopt;
            auto t0 = Clock::now();
            // the second input's style first: when it cannot be made, the first's is still the
            // one made before, which takeFrame then brings back (a style that cannot be made)
            std::shared_ptr<style::Style> styleB;
            if (stylesB && job.specB) styleB = stylesB->make(*job.specB);
            const auto style = styles.make(job.spec);
            d.times.styleMs = msSince(t0);
            if (abandon()) return std::nullopt;
            t0 = Clock::now();
            style->frame(job.plane, job.T, list);
            d.times.styleMs += msSince(t0);
            if (abandon()) return std::nullopt;
            t0 = Clock::now();
            backend.draw(list, styleB ? imageA : d.image);
            d.times.drawMs = msSince(t0);
            if (styleB) { // the second input on the same plane and frame, composed with the first
                if (abandon()) return std::nullopt;
                t0 = Clock::now();
                styleB->frame(job.plane, job.T, listB);
                d.times.styleMs += msSince(t0);
                if (abandon()) return std::nullopt;
                t0 = Clock::now();
                backend.draw(listB, imageB);
                d.image = pipeline::compose(imageA, imageB, *compose, withName);
                d.times.drawMs += msSince(t0);
            }
        } catch (const std::exception& e) {
            d.error = e.what();
            d.image = Image(0, 0, {});
        }
        d.made = styles.made;
        d.made1 = bool(styles.style);
        return d;
    }
};

void ViewerModel::checkInputs(const ViewerOptions& o)
{
    if (o.input.empty()) throw ValueError("view: no input (expected a video, sequence or .vdb)");
    if (o.backend != "cpu" && o.backend != "gl") throw ValueError("--backend " + printable(o.backend) + ": expected cpu or gl");
    pipeline::parseSweepAxis(o.sweep, "--sweep");
    if (o.with.empty() && (!o.withParams.empty() || !o.compose.empty()))
        throw ValueError((o.withParams.empty() ? "--compose " + printable(o.compose) : "--with-params " + printable(o.withParams)) +
                         " without --with (expected a second input to compose with)");
    if (!o.with.empty()) {
        pipeline::parseCompose(o.compose.empty() ? "beside" : o.compose, "--compose");
        if (!o.solids.empty())
            throw ValueError("--with " + printable(o.with) + " with --solids " + printable(o.solids) +
                             ": each input grows its own solids (expected one or the other)");
    }
    style::StyleParams p = o.params.empty() ? style::StyleParams{} : style::readStyleParams(o.params);
    if (!o.style.empty() && !style::styleKindOf(o.style, p.style))
        throw ValueError("--style " + printable(o.style) + ": expected paint, voronoi, shards, mosaic, tiles or slice");
    if (!o.lines.empty()) solids::readCuttingLines(o.lines, 0, 0);
    if (!o.solids.empty()) checkReadable(o.solids, "solids file");
    if (!o.recipe.empty()) { // read and checked against the first style's recipe
        pipeline::SceneRequest req;
        req.solids = o.solids;
        pipeline::applyRecipeFile(p, o.recipe, req);
    }
    checkReadable(o.input, "input");
    volume::detectSource(o.input); // an input of no known kind: IoError naming it
    for (const auto& f : volume::inputFiles(o.input)) checkReadable(f, "input");
    if (o.with.empty()) return;
    // Several cubes at once: the second input, its style file (the first's style) and the composition.
    if (!o.withParams.empty()) {
        style::StyleParams q = style::readStyleParams(o.withParams);
        if (!o.style.empty()) style::styleKindOf(o.style, q.style);
        if (q.style != p.style)
            throw ValueError("--with-params " + printable(o.withParams) + ": style " + style::toString(q.style) +
                             ", the first input's is " + style::toString(p.style) +
                             " (expected one style for both; --style sets it for both)");
    }
    checkReadable(o.with, "--with input");
    volume::detectSource(o.with);
    for (const auto& f : volume::inputFiles(o.with)) checkReadable(f, "--with input");
}

int ViewerModel::tilesAcross() const { return mCompose && mCompose->mode == pipeline::ComposeMode::Beside ? 2 : 1; }
int ViewerModel::tilesDown() const { return mCompose && mCompose->mode == pipeline::ComposeMode::Above ? 2 : 1; }

ViewerModel::Spec ViewerModel::specB() const
{
    Spec s{mParamsB, {}, mVersion};
    s.params.style = mParams.style;
    if (mLinesFollow) {
        s.params.shards.lines = mParams.shards.lines;
        s.lines = mLines;
    }
    return s;
}

ViewerModel::ViewerModel(const ViewerOptions& o, const pipeline::StageProgress& progress) : mOpt(o)
{
    checkInputs(mOpt);
    // Every file first, each error naming its file: nothing is built for a run that fails.
    mParams = mOpt.params.empty() ? style::StyleParams{} : style::readStyleParams(mOpt.params);
    if (!mOpt.style.empty() && !style::styleKindOf(mOpt.style, mParams.style))
        throw ValueError("--style " + printable(mOpt.style) + ": expected paint, voronoi, shards, mosaic, tiles or slice");
    if (!mOpt.lines.empty()) {
        mLines = solids::readCuttingLines(mOpt.lines, 0, 0);
        mParams.shards.lines = mOpt.lines;
        mSelected = int(mLines.size()) - 1;
    }
    mBackend = std::make_unique<BackendHolder>();
    if (mOpt.backend == "gl") {
        try {
            auto b = std::make_unique<GlBackend>();
            mBackendName = "gl: " + b->description();
            mBackend->backend = std::move(b);
        } catch (const ValueError& e) {
            throw ValueError(std::string("--backend gl: ") + e.what() + " (--backend cpu needs no OpenGL)");
        }
    } else {
        mBackend->backend = pipeline::cpuBackend(false);
        mBackendName = "cpu rasteriser";
    }
    mStyles = std::make_unique<Styles>();
    mStyles->opt = mOpt;
    mStyles->firstKind = mParams.style;
    mStyles->first.solids = mOpt.solids;
    if (!mOpt.recipe.empty()) pipeline::applyRecipeFile(mParams, mOpt.recipe, mStyles->first);
    auto data = mStyles->scene(mParams, progress);
    mDims.width = data->scene.width;
    mDims.height = data->scene.height;
    mDims.depth = data->scene.depth;
    mDims.fps = data->scene.fps;
    mDims.source = mOpt.input;
    const auto kind = mParams.style;
    mParams = data->params; // rings shrunk to a short clip
    mParams.style = kind;
    if (!mOpt.with.empty()) { // the second input: its own scene, from the same request (recipe, sweep)
        mCompose = pipeline::parseCompose(mOpt.compose.empty() ? "beside" : mOpt.compose, "--compose");
        mLinesFollow = !mOpt.lines.empty();
        // the second's style file, else the first's (as render --with reads them)
        const std::string& fileB = mOpt.withParams.empty() ? mOpt.params : mOpt.withParams;
        mParamsB = fileB.empty() ? style::StyleParams{} : style::readStyleParams(fileB);
        mParamsB.style = kind;
        if (!mOpt.lines.empty()) mParamsB.shards.lines = mOpt.lines;
        mStylesB = std::make_unique<Styles>();
        mStylesB->opt = mOpt;
        mStylesB->opt.input = mOpt.with;
        mStylesB->firstKind = kind;
        mStylesB->first = mStyles->first; // the recipe (never --solids: refused with --with)
        pipeline::StageProgress progressB;
        if (progress) progressB = [&progress](const std::string& name) { return progress(name + " (--with)"); };
        auto dataB = mStylesB->scene(specB().params, progressB);
        const auto& a = data->scene;
        const auto& b = dataB->scene;
        if (b.width != a.width || b.height != a.height || b.depth != a.depth)
            throw ValueError("--with " + printable(mOpt.with) + ": " + std::to_string(b.width) + "x" + std::to_string(b.height) +
                             "x" + std::to_string(b.depth) + ", the first input " + std::to_string(a.width) + "x" +
                             std::to_string(a.height) + "x" + std::to_string(a.depth) +
                             " (expected the same size: the viewer cuts both by one plane)");
        mParamsB = dataB->params; // rings shrunk to a short clip
        mParamsB.style = kind;
    }
    mStyles->make(spec());
    if (mStylesB) mStylesB->make(specB());
    resetPlane();
}

ViewerModel::~ViewerModel() { mAsync.reset(); } // the render thread first: it uses the back end and the styles

void ViewerModel::changed(const style::StyleParams& before)
{
    const auto old = mVersion++;
    if (mAsync) return; // the render thread makes it with the next frame
    try {
        mStyles->make(spec());
        if (mStylesB) mStylesB->make(specB());
    } catch (...) {
        mParams = before;
        mVersion = old; // the style made at it is still there (the first's made again if the second failed)
        if (mStylesB && mStyles->version != old) mStyles->version = 0;
        if (mStylesB && mStylesB->version != old) mStylesB->version = 0;
        throw;
    }
    // what the style was made from: a ring shrunk to the clip
    mParams.shards.ring = mStyles->made.style == style::StyleKind::Shards ? mStyles->made.shards.ring : mParams.shards.ring;
    mParams.mosaic.ring = mStyles->made.style == style::StyleKind::Mosaic ? mStyles->made.mosaic.ring : mParams.mosaic.ring;
}

std::shared_ptr<const std::vector<solids::Solid>> ViewerModel::solids() const
{
    std::lock_guard<std::mutex> l(mStyles->mutex);
    const auto it = mStyles->scenes.find(mParams.style);
    if (it == mStyles->scenes.end() || !it->second.data || !it->second.data->scene.solids) return nullptr;
    return std::shared_ptr<const std::vector<solids::Solid>>(it->second.data, it->second.data->scene.solids);
}

bool ViewerModel::sceneReady(style::StyleKind k) const
{
    std::lock_guard<std::mutex> l(mStyles->mutex);
    return mStyles->scenes.count(k) > 0;
}

void ViewerModel::setStyle(style::StyleKind k)
{
    const style::StyleParams before = mParams;
    mParams.style = k;
    changed(before);
    mMessage = std::string("style ") + style::toString(k) + (mAsync && !sceneReady(k) ? " (building its scene)" : "");
}

bool ViewerModel::cycleStyle()
{
    const auto at = std::find(kCycle.begin(), kCycle.end(), mParams.style) - kCycle.begin();
    std::string errors;
    for (std::size_t i = 1; i < kCycle.size(); ++i) {
        const auto k = kCycle[(at + i) % kCycle.size()];
        const auto failed = mFailed.find(k);
        if (failed != mFailed.end()) { // known not to be made (render thread)
            errors += (errors.empty() ? "" : "; ") + failed->second;
            continue;
        }
        try {
            setStyle(k);
            if (!errors.empty()) mMessage += " (skipped: " + errors + ")";
            return true;
        } catch (const Error& e) {
            errors += (errors.empty() ? "" : "; ") + std::string(e.what());
        }
    }
    mMessage = "no other style can be made: " + errors;
    return false;
}

// --- plane ------------------------------------------------------------------------------

void ViewerModel::setPlane(Vec3 c, Vec3 n)
{
    if (!(length(n) > 0)) throw ValueError("viewer plane: zero normal (expected a non-zero vector)");
    c.x = std::clamp(c.x, -0.5, mDims.width - 0.5);
    c.y = std::clamp(c.y, -0.5, mDims.height - 0.5);
    c.z = std::clamp(c.z, -0.5, mDims.depth - 0.5);
    mPlane.center = c;
    mPlane.normal = normalised(n);
}

void ViewerModel::resetPlane()
{
    mPlane.center = {(mDims.width - 1) / 2.0, (mDims.height - 1) / 2.0, double(mFrame)};
    mPlane.normal = {0, 0, 1};
}

void ViewerModel::step(int frames)
{
    const int D = mDims.depth;
    const int f = ((mFrame + frames) % D + D) % D;
    mPlane.center.z += f - mFrame;
    mPlane.center.z = std::clamp(mPlane.center.z, -0.5, D - 0.5);
    mFrame = f;
}

volume::SliceGeometry ViewerModel::geometry(double scale) const
{
    volume::PlaneKey k = currentKey();
    const volume::SliceGeometry full = volume::resolvePlane(k.plane, mDims);
    // A time plane stays at full resolution: at another it would not be a time plane, and the
    // styles' general path costs 1x to 17x their time-plane path there (README, cubist view).
    const bool timePlane = mPlane.normal.x == 0 && mPlane.normal.y == 0;
    if (scale >= 1 || timePlane) return volume::interpolatePlane({k}, 0, mDims, full.width, full.height);
    const int w = std::max(1, int(std::lround(full.width * scale))), h = std::max(1, int(std::lround(full.height * scale)));
    return volume::interpolatePlane({k}, 0, mDims, w, h);
}

volume::PlaneKey ViewerModel::currentKey() const
{
    volume::PlaneKey k;
    k.frame = mFrame;
    const bool timePlane = mPlane.normal.x == 0 && mPlane.normal.y == 0;
    if (timePlane) { // the frame itself, exactly as --time cuts it
        k.plane = volume::PlaneSpec::pointNormal({(mDims.width - 1) / 2.0, (mDims.height - 1) / 2.0, mPlane.center.z},
                                                 {0, 0, 1});
        k.plane.extentW = mDims.width;
        k.plane.extentH = mDims.height;
    } else {
        // the fitted lattice's own centre and extent, so that the key holds what is shown
        const auto g = volume::resolvePlane(volume::PlaneSpec::pointNormal(mPlane.center, mPlane.normal), mDims);
        const Vec3 U = double(g.width) * g.du, V = double(g.height) * g.dv;
        k.plane = volume::PlaneSpec::pointNormal(g.origin + 0.5 * U + 0.5 * V, mPlane.normal,
                                                 -1.0 * normalised(V));
        k.plane.extentW = length(U);
        k.plane.extentH = length(V);
    }
    return k;
}

// --- parameters ---------------------------------------------------------------------------

std::vector<Slider> ViewerModel::sliders() const
{
    using K = style::StyleKind;
    std::vector<Slider> s;
    switch (mParams.style) {
    case K::Paint: s = {{"paint.fraction", 0.01, 1}, {"paint.length", 1, 60}, {"paint.width", 1, 30}}; break;
    case K::Voronoi: s = {{"voronoi.radius", 0, 100}, {"voronoi.time_scale", 0.1, 20}}; break;
    case K::Shards: {
        const double r = std::max(1, mParams.shards.ring);
        s = {{"shards.zoom", 0.25, 4}, {"shards.time_offset", -r, r}, {"shards.time_jitter", 0, r}};
        break;
    }
    case K::Mosaic: s = {{"mosaic.time_jitter", 0, double(std::max(1, mParams.mosaic.ring))}, {"mosaic.rotate_jitter", 0, 30}}; break;
    case K::Tiles: {
        // no deeper than the kd-tree that was built (or will be, while it is built)
        int depth = pipeline::defaultRecipe(mParams).kdTree.depth;
        {
            std::lock_guard<std::mutex> l(mStyles->mutex);
            const auto it = mStyles->scenes.find(K::Tiles);
            if (it != mStyles->scenes.end()) depth = it->second.kdDepth;
            else if (mStyles->firstKind == K::Tiles && mStyles->first.kdTree) depth = mStyles->first.kdTree->depth;
        }
        s = {{"tiles.depth", 0, double(std::max(1, depth))}, {"tiles.line_width", 0, 4}};
        break;
    }
    case K::Slice: s = {{"slice.saturation", 0, 3}}; break;
    }
    s.push_back({"transform.time_shift", -8, 8});
    s.push_back({"transform.jitter_time", 0, 8});
    return s;
}

double ViewerModel::param(const std::string& key) const
{
    nlohmann::json j = nlohmann::json::parse(style::toJson(mParams));
    const auto* v = lookup(j, key);
    if (!v || !v->is_number()) throw ValueError("viewer: no numeric style key " + printable(key));
    return v->get<double>();
}

void ViewerModel::setParam(const std::string& key, double value)
{
    nlohmann::json j = nlohmann::json::parse(style::toJson(mParams));
    auto* v = lookup(j, key);
    if (!v || !v->is_number()) throw ValueError("viewer: no numeric style key " + printable(key));
    if (v->is_number_integer()) *v = std::lround(value);
    else *v = value;
    // the style file's own reader checks the value (its key and range named)
    style::StyleParams p = style::parseStyleParams(j.dump(), "slider " + key);
    const style::StyleParams before = mParams;
    mParams = p;
    changed(before);
}

void ViewerModel::saveParams(const std::string& path) const { writeText(path, style::toJson(mParams)); }

// --- rendering ---------------------------------------------------------------------------

void ViewerModel::requestFrame(double scale)
{
    if (!mAsync)
        mAsync = std::make_unique<Async>(*mStyles, mStylesB.get(), mCompose, "--with " + printable(mOpt.with),
                                         *mBackend->backend, mOpt.showEveryMs);
    Async::Job j;
    j.plane = geometry(scale);
    j.T = mFrame;
    j.spec = spec();
    if (mStylesB) j.specB = specB();
    j.asked = Clock::now();
    mAsync->request(std::move(j));
}

ViewerModel::Taken ViewerModel::takeFrame(double* latencyMs)
{
    if (!mAsync) return Taken::Nothing;
    std::optional<Async::Done> got;
    {
        std::lock_guard<std::mutex> l(mAsync->mutex);
        if (!mAsync->done) return Taken::Nothing;
        got = std::move(mAsync->done);
        mAsync->done.reset();
    }
    auto& d = *got;
    if (latencyMs) *latencyMs = msSince(d.asked);
    if (!d.error.empty()) {
        mMessage = "could not draw: " + d.error;
        // The parameters of the request that failed, still in effect: back to those the style
        // was last made from (a style that could not be made is skipped by cycleStyle).
        if (d.version == mVersion && d.made1) {
            if (d.made.style != mParams.style) {
                mFailed[mParams.style] = d.error;
                mMessage = std::string("style ") + style::toString(mParams.style) + " cannot be made: " + d.error;
                mParams.style = d.made.style;
            } else {
                mParams = d.made;
            }
            ++mVersion;
        }
        return Taken::Failed;
    }
    mImage = std::move(d.image);
    mShown = d.plane;
    mTimes = d.times;
    if (d.made1 && d.made.style == mParams.style) { // a ring shrunk to the clip when its scene was built
        if (d.made.style == style::StyleKind::Shards) mParams.shards.ring = d.made.shards.ring;
        if (d.made.style == style::StyleKind::Mosaic) mParams.mosaic.ring = d.made.mosaic.ring;
    }
    return Taken::Frame;
}

ViewerModel::Taken ViewerModel::waitIdle()
{
    if (!mAsync) return Taken::Nothing;
    mAsync->waitIdle();
    return takeFrame();
}

ViewerModel::AsyncStats ViewerModel::asyncStats() const
{
    if (!mAsync) return {};
    std::lock_guard<std::mutex> l(mAsync->mutex);
    return mAsync->stats;
}

void ViewerModel::setRenderHook(std::function<void()> h)
{
    if (!mAsync)
        mAsync = std::make_unique<Async>(*mStyles, mStylesB.get(), mCompose, "--with " + printable(mOpt.with),
                                         *mBackend->backend, mOpt.showEveryMs);
    std::lock_guard<std::mutex> l(mAsync->mutex);
    mAsync->hook = std::move(h);
}

const Image& ViewerModel::render(double scale)
{
    if (mAsync) waitIdle(); // one back end and one style maker: never two frames at once
    const auto g = geometry(scale);
    auto t0 = Clock::now();
    const auto style = mStyles->make(spec());
    const auto styleB = mStylesB ? mStylesB->make(specB()) : nullptr;
    style->frame(g, mFrame, mList);
    mTimes.styleMs = msSince(t0);
    t0 = Clock::now();
    mBackend->backend->draw(mList, styleB ? mImageA : mImage);
    mTimes.drawMs = msSince(t0);
    if (styleB) { // the second input on the same plane and frame, composed with the first
        t0 = Clock::now();
        styleB->frame(g, mFrame, mListB);
        mTimes.styleMs += msSince(t0);
        t0 = Clock::now();
        mBackend->backend->draw(mListB, mImageB);
        mImage = pipeline::compose(mImageA, mImageB, *mCompose, "--with " + printable(mOpt.with));
        mTimes.drawMs += msSince(t0);
    }
    mShown = g;
    return mImage;
}

double ViewerModel::renderOffline(double scale)
{
    if (mAsync) waitIdle();
    if (!mOffline) {
        mOffline = std::make_unique<BackendHolder>();
        mOffline->backend = pipeline::cpuBackend(false);
    }
    const auto style = mStyles->make(spec());
    const auto styleB = mStylesB ? mStylesB->make(specB()) : nullptr;
    const auto g = geometry(scale);
    const auto t0 = Clock::now();
    pipeline::Player player(*style, *mOffline->backend);
    player.frame(mFrame, g, mOfflineImage);
    if (styleB) { // as render --with: the second's frame, composed
        pipeline::Player playerB(*styleB, *mOffline->backend);
        Image b;
        playerB.frame(mFrame, g, b);
        mOfflineImage = pipeline::compose(mOfflineImage, b, *mCompose, "--with " + printable(mOpt.with));
    }
    return msSince(t0);
}

std::size_t ViewerModel::primitives() const
{
    std::size_t n = 0;
    for (const auto& l : mList.layers)
        std::visit([&](const auto& x) {
            using T = std::decay_t<decltype(x)>;
            if constexpr (std::is_same_v<T, draw::SpriteLayer>) n += x.sprites.size();
            else if constexpr (std::is_same_v<T, draw::PolygonLayer>) n += x.polygons.size();
            else if constexpr (std::is_same_v<T, draw::CellLayer>) n += x.cells.size();
            else if constexpr (std::is_same_v<T, draw::LineLayer>) n += x.lines.size();
            else n += 1;
        }, l);
    return n;
}

// --- keys --------------------------------------------------------------------------------

void ViewerModel::addKey()
{
    Key k{currentKey(), mImage};
    auto it = std::find_if(mKeys.begin(), mKeys.end(), [&](const Key& x) { return x.key.frame == k.key.frame; });
    if (it != mKeys.end()) *it = k;
    else mKeys.push_back(k);
    std::stable_sort(mKeys.begin(), mKeys.end(), [](const Key& a, const Key& b) { return a.key.frame < b.key.frame; });
    mMessage = "plane key at frame " + std::to_string(mFrame) + " (" + std::to_string(mKeys.size()) + " keys)";
}

std::string ViewerModel::keysJson() const
{
    nlohmann::json keys = nlohmann::json::array();
    for (const auto& k : mKeys) {
        const auto& p = k.key.plane;
        keys.push_back({{"frame", k.key.frame},
                        {"center", {p.center.x, p.center.y, p.center.z}},
                        {"normal", {p.normal.x, p.normal.y, p.normal.z}},
                        {"up", {p.up.x, p.up.y, p.up.z}},
                        {"extent", {p.extentW, p.extentH}}});
    }
    return nlohmann::json{{"keys", keys}}.dump(1) + "\n";
}

void ViewerModel::saveKeys(const std::string& path) const
{
    if (mKeys.empty()) throw ValueError(printable(path) + ": no plane keys recorded (expected at least one: key k)");
    writeText(path, keysJson());
}

std::vector<Image> ViewerModel::keyImages() const
{
    std::vector<Image> out;
    for (const auto& k : mKeys) out.push_back(k.shown);
    return out;
}

// --- cutting lines -----------------------------------------------------------------------

void ViewerModel::newLine()
{
    mNewLine = true;
    mPendingCentre = false;
    mMessage = "new line: click its centre, then its direction";
}

void ViewerModel::selectLine(int i)
{
    if (mLines.empty()) return;
    const int n = int(mLines.size());
    mSelected = ((i % n) + n) % n;
}

void ViewerModel::clickLine(double u, double v)
{
    // The clicked point in index space, then in the frame's coordinates (pixel centres at
    // +0.5, as the cutting lines have them).
    const auto& g = mShown;
    const Vec3 p = g.origin + u * g.du + v * g.dv;
    const double x = p.x + 0.5, y = p.y + 0.5;
    if (!mPendingCentre) {
        mCentreX = x;
        mCentreY = y;
        mCentreFrame = std::round(p.z);
        mPendingCentre = true;
        mMessage = "line centre at (" + std::to_string(x) + ", " + std::to_string(y) + "), frame " +
                   std::to_string(int(mCentreFrame)) + ": click its direction";
        return;
    }
    mPendingCentre = false;
    double dx = x - mCentreX, dy = y - mCentreY;
    if (!(std::hypot(dx, dy) > 1e-9)) {
        mMessage = "line direction of zero length: click a point away from the centre";
        return;
    }
    solids::CuttingLineKey key;
    key.frame = mCentreFrame;
    key.center = {mCentreX, mCentreY};
    key.direction = {dx, dy};
    if (mNewLine || mSelected < 0 || mSelected >= int(mLines.size())) {
        if (mLines.size() >= 64) {
            mMessage = "at most 64 cutting lines";
            return;
        }
        mLines.push_back({});
        mSelected = int(mLines.size()) - 1;
    }
    mNewLine = false;
    auto& keys = mLines[mSelected].keys;
    auto it = std::find_if(keys.begin(), keys.end(), [&](const solids::CuttingLineKey& k) { return k.frame == key.frame; });
    if (it != keys.end()) *it = key;
    else keys.push_back(key);
    std::stable_sort(keys.begin(), keys.end(), [](const auto& a, const auto& b) { return a.frame < b.frame; });
    mMessage = "line " + std::to_string(mSelected) + ": key at frame " + std::to_string(int(key.frame)) + " (" +
               std::to_string(keys.size()) + " keys)";
    linesChanged();
}

void ViewerModel::moveLine(double u, double v, bool centre)
{
    if (mSelected < 0 || mSelected >= int(mLines.size())) {
        mMessage = "no line selected: place one with two clicks first";
        return;
    }
    mPendingCentre = false;
    const Vec3 p = mShown.origin + u * mShown.du + v * mShown.dv;
    const double x = p.x + 0.5, y = p.y + 0.5, frame = std::round(p.z);
    auto& line = mLines[mSelected];
    solids::Point2 c, d;
    line.at(frame, c, d);
    solids::CuttingLineKey key;
    key.frame = frame;
    key.center = centre ? solids::Point2{x, y} : c;
    key.direction = centre ? d : solids::Point2{x - c[0], y - c[1]};
    if (!(std::hypot(key.direction[0], key.direction[1]) > 1e-9)) {
        mMessage = "line direction of zero length: click a point away from the centre";
        return;
    }
    auto& keys = line.keys;
    auto it = std::find_if(keys.begin(), keys.end(), [&](const solids::CuttingLineKey& k) { return k.frame == frame; });
    if (it != keys.end()) *it = key;
    else keys.push_back(key);
    std::stable_sort(keys.begin(), keys.end(), [](const auto& a, const auto& b) { return a.frame < b.frame; });
    mMessage = "line " + std::to_string(mSelected) + ": " + (centre ? "centre" : "direction") + " moved, key at frame " +
               std::to_string(int(frame)) + " (" + std::to_string(keys.size()) + " keys)";
    linesChanged();
}

void ViewerModel::linesChanged()
{
    mLinesFollow = true;
    mFailed.erase(style::StyleKind::Shards);
    if (mParams.style == style::StyleKind::Shards) changed(mParams);
}

std::string ViewerModel::linesJson() const
{
    nlohmann::json lines = nlohmann::json::array();
    for (const auto& l : mLines) {
        nlohmann::json keys = nlohmann::json::array();
        for (const auto& k : l.keys)
            keys.push_back({{"frame", k.frame},
                            {"center", {k.center[0], k.center[1]}},
                            {"direction", {k.direction[0], k.direction[1]}}});
        lines.push_back({{"keys", keys}});
    }
    return nlohmann::json{{"lines", lines}}.dump(1) + "\n";
}

void ViewerModel::saveLines(const std::string& path)
{
    if (mLines.empty()) throw ValueError(printable(path) + ": no cutting lines placed (expected at least one: l, then two clicks)");
    writeText(path, linesJson());
    const style::StyleParams before = mParams;
    mParams.shards.lines = path; // its scene is built again from the file when next shown
    mLinesFollow = true;
    mFailed.erase(style::StyleKind::Shards);
    if (mParams.style == style::StyleKind::Shards) changed(before);
}

} // namespace cubist::viewer
