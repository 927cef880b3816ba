#include <cubist/core/error.h>
#include <cubist/core/progress.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>

namespace cubist {
namespace {
std::atomic<bool> gLineOpen{false};
}

bool progressLineOpen() { return gLineOpen.load(); }

void reportProgress(const ProgressFn& fn, std::int64_t done, std::int64_t total)
{
    if (fn && !fn(done, total)) throw Cancelled("cancelled at " + std::to_string(done) + " of " +
                                                std::to_string(total));
}

bool ProgressBar::enabledByDefault()
{
    if (const char* env = std::getenv("CUBIST_PROGRESS")) return std::string(env) != "0";
    return isatty(STDERR_FILENO) != 0;
}

ProgressBar::ProgressBar(std::string label)
    : mLabel(std::move(label)), mStart(std::chrono::steady_clock::now()), mLastDraw(mStart),
      mEnabled(enabledByDefault())
{
}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::update(std::int64_t done, std::int64_t total)
{
    mDone = done;
    mTotal = total;
    if (!mEnabled || mFinished) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - mStart < std::chrono::seconds(1)) return;
    if (mShown && now - mLastDraw < std::chrono::milliseconds(100)) return;
    mLastDraw = now;
    draw();
}

void ProgressBar::draw()
{
    constexpr int kWidth = 30;
    const double frac = mTotal > 0 ? std::min(1.0, double(mDone) / double(mTotal)) : 0.0;
    const int filled = int(frac * kWidth + 0.5);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - mStart).count();
    std::fprintf(stderr, "\r%s [%.*s%*s] %3d%% %lld/%lld %.1fs", mLabel.c_str(), filled,
                 "==============================", kWidth - filled, "", int(frac * 100 + 0.5),
                 static_cast<long long>(mDone), static_cast<long long>(mTotal), secs);
    std::fflush(stderr);
    mShown = true;
    gLineOpen = true;
}

void ProgressBar::finish()
{
    if (mFinished) return;
    mFinished = true;
    if (!mShown) return;
    draw();
    std::fputc('\n', stderr);
    gLineOpen = false;
}

ProgressFn ProgressBar::fn()
{
    return [this](std::int64_t done, std::int64_t total) {
        update(done, total);
        return true;
    };
}

} // namespace cubist
