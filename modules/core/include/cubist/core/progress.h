#pragma once
// Progress reporting for long operations: library code calls a Progress; the CLI shows a bar.
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>

namespace cubist {

/// Called with work done so far and total work (same units). Returning false cancels: the
/// operation then throws cubist::Cancelled. Called from the calling thread only.
using ProgressFn = std::function<bool(std::int64_t done, std::int64_t total)>;

/// Invokes an optional callback; throws Cancelled when it asks to stop.
void reportProgress(const ProgressFn& fn, std::int64_t done, std::int64_t total);

/// True while a progress bar has drawn on stderr and not yet ended its line (an interrupt
/// message then starts on a fresh line).
bool progressLineOpen();

/// A text progress bar on stderr. It stays silent for the first second (short work shows
/// nothing), redraws at most 10 times a second, and draws only when enabled: by default when
/// stderr is a terminal; CUBIST_PROGRESS=1 forces it on, CUBIST_PROGRESS=0 off.
class ProgressBar {
public:
    explicit ProgressBar(std::string label);
    ~ProgressBar();
    ProgressBar(const ProgressBar&) = delete;
    ProgressBar& operator=(const ProgressBar&) = delete;

    void update(std::int64_t done, std::int64_t total);
    /// Draws the final state (if the bar was ever shown) and ends the line.
    void finish();
    /// A ProgressFn that forwards to this bar; never cancels.
    ProgressFn fn();

    static bool enabledByDefault();

private:
    std::string mLabel;
    std::chrono::steady_clock::time_point mStart, mLastDraw;
    std::int64_t mDone = 0, mTotal = 0;
    bool mEnabled = false, mShown = false, mFinished = false;
    void draw();
};

} // namespace cubist
