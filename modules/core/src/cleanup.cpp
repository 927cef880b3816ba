#include <cubist/core/cleanup.h>
#include <cubist/core/progress.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <mutex>
#include <pthread.h>
#include <signal.h>
#include <sys/stat.h>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

namespace fs = std::filesystem;

namespace cubist {
namespace {

struct Registry {
    std::mutex m;
    std::vector<std::pair<std::string, bool>> paths; // in registration order
};

/// A copy of stderr taken at start-up: the interrupt line reaches the user even while a
/// decoder has fd 2 muted (libpng's warnings are silenced that way).
int gStderr = 2;

Registry& registry()
{
    static Registry* r = new Registry; // never destroyed: the signal thread may use it at exit
    return *r;
}

void cleanupAndExit(int sig)
{
    Registry& r = registry();
    r.m.lock(); // held until _exit: no new temporary can be registered meanwhile
    // Files first, then folders newest first, so that nested created folders empty out.
    for (const auto& [p, folder] : r.paths)
        if (!folder) ::unlink(p.c_str());
    for (auto it = r.paths.rbegin(); it != r.paths.rend(); ++it)
        if (it->second) ::rmdir(it->first.c_str());
    const char* name = sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : sig == SIGHUP ? "SIGHUP" : "a signal";
    char line[128];
    const int n = std::snprintf(line, sizeof line, "%scubist: error: interrupted by %s (temporary files removed)\n",
                                progressLineOpen() ? "\n" : "", name);
    std::fflush(stderr);
    if (n > 0 && ::write(gStderr, line, std::size_t(n)) < 0) {
    }
    ::_exit(128 + sig);
}

} // namespace

void installInterruptCleanup()
{
    static std::once_flag once;
    std::call_once(once, [] {
        const int copy = ::fcntl(2, F_DUPFD_CLOEXEC, 3);
        if (copy >= 0) gStderr = copy;
        sigset_t set;
        sigemptyset(&set);
        sigaddset(&set, SIGINT);
        sigaddset(&set, SIGTERM);
        sigaddset(&set, SIGHUP);
        pthread_sigmask(SIG_BLOCK, &set, nullptr);
        std::thread([set] {
            int sig = 0;
            while (sigwait(&set, &sig) != 0) {
            }
            cleanupAndExit(sig);
        }).detach();
    });
}

void registerTemporary(const std::string& path, bool folder)
{
    Registry& r = registry();
    std::lock_guard<std::mutex> lock(r.m);
    r.paths.emplace_back(path, folder);
}

bool createTemporaryFolder(const std::string& path, std::error_code& ec)
{
    Registry& r = registry();
    std::lock_guard<std::mutex> lock(r.m);
    ec.clear();
    if (::mkdir(path.c_str(), 0777) != 0) {
        const int err = errno;
        struct stat st {};
        if (err != EEXIST || ::stat(path.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
            ec = std::error_code(err, std::generic_category()); // as std::filesystem::create_directory
        return false;
    }
    r.paths.emplace_back(path, true);
    return true;
}

void unregisterTemporary(const std::string& path)
{
    Registry& r = registry();
    std::lock_guard<std::mutex> lock(r.m);
    auto it = std::find_if(r.paths.rbegin(), r.paths.rend(), [&](const auto& e) { return e.first == path; });
    if (it != r.paths.rend()) r.paths.erase(std::next(it).base());
}

int removeStaleTemporaries(const std::string& dir)
{
    int removed = 0;
    std::error_code ec;
    const std::string marker = temporaryMarker();
    for (fs::directory_iterator it(dir.empty() ? "." : dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        const auto at = name.find(marker);
        if (name.empty() || name[0] != '.' || at == std::string::npos) continue;
        // ".NAME.cubist-tmp-PID-N.EXT": the PID is the digits after the marker.
        std::size_t i = at + marker.size(), j = i;
        while (j < name.size() && name[j] >= '0' && name[j] <= '9') ++j;
        if (j == i || j - i > 9 || j >= name.size() || name[j] != '-') continue;
        const long pid = std::stol(name.substr(i, j - i));
        if (pid <= 0 || pid == long(::getpid())) continue;
        if (::kill(pid_t(pid), 0) == 0 || errno != ESRCH) continue; // alive, or not ours to judge
        std::error_code rec;
        if (it->is_regular_file(rec) && fs::remove(it->path(), rec)) ++removed;
    }
    return removed;
}

} // namespace cubist
