// peak_rss COMMAND [ARGS...]: runs COMMAND (its stdout to /dev/null, stderr kept) and prints
// "<peak RSS in bytes> <wall seconds> <exit status>" on stdout.
//
// Why a separate tool: Linux carries a process's RSS high-water mark into the ru_maxrss of a
// child it forks or spawns (exec records the old address space's peak), so a benchmark that
// holds a gigabyte would see every child it starts "peak" at a gigabyte. This program is tiny
// and links nothing but libc, so the peaks it reports are its child's own.
#include <chrono>
#include <cstdio>
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

int main(int argc, char** argv)
{
    if (argc < 2) {
        std::fprintf(stderr, "usage: peak_rss COMMAND [ARGS...]\n");
        return 2;
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    const auto start = std::chrono::steady_clock::now();
    pid_t pid = 0;
    if (const int err = posix_spawnp(&pid, argv[1], &actions, nullptr, argv + 1, environ)) {
        std::fprintf(stderr, "peak_rss: cannot run %s (error %d)\n", argv[1], err);
        return 2;
    }
    int status = 0;
    rusage usage{};
    if (wait4(pid, &status, 0, &usage) != pid) {
        std::perror("peak_rss: wait4");
        return 2;
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    // ru_maxrss is in kilobytes on Linux.
    std::printf("%lld %.6f %d\n", static_cast<long long>(usage.ru_maxrss) * 1024, seconds, code);
    return 0;
}
