// cubist cache list|clear [INPUT]: where the caches of derived fields and solids are, what they
// hold, and removing them (only the files cubist writes; see analysis/cache.h).
#include "commands.h"

#include <cubist/analysis/cache.h>
#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>

#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <memory>

namespace fs = std::filesystem;

namespace cubist::app {
namespace {

std::string when(std::int64_t ns)
{
    const std::time_t t = std::time_t(ns / 1000000000);
    std::tm tm {};
    localtime_r(&t, &tm);
    char b[32];
    std::strftime(b, sizeof b, "%Y-%m-%d %H:%M:%S", &tm);
    return b;
}

std::string plural(std::size_t n, const char* one, const char* many)
{
    return std::to_string(n) + " " + (n == 1 ? one : many);
}

std::string rootWords()
{
    if (!analysis::cacheRoot().empty()) return "the cache root (--cache-dir or CUBIST_CACHE_DIR)";
    return "the fallback root for inputs whose folder is not writable ($XDG_CACHE_HOME/cubist, else "
           "~/.cache/cubist; caches beside an input: cubist cache list INPUT)";
}

std::string capWords()
{
    const std::uint64_t cap = analysis::cacheMax();
    return cap > 0 ? "cap " + formatBytes(double(cap)) : "no cap";
}

/// One folder: a line with its name (and input), a line per file, and its total.
void printFolder(const analysis::CacheFolderInfo& f, const std::string& indent)
{
    std::printf("%s%s%s\n", indent.c_str(), printable(f.dir).c_str(),
                f.input.empty() ? "" : ("  (input " + printable(f.input) + ")").c_str());
    if (f.link) {
        std::printf("%s  a symbolic link: not followed\n", indent.c_str());
        return;
    }
    for (const auto& file : f.files)
        std::printf("%s  %-34s %10s  last use %s%s\n", indent.c_str(),
                    printable(fs::path(file.path).filename().string()).c_str(), formatBytes(double(file.bytes)).c_str(),
                    when(file.lastUseNs).c_str(),
                    file.chunks > 0   ? ("  (" + plural(std::size_t(file.chunks), "chunk", "chunks") + ")").c_str()
                    : file.chunkFolder ? "  (no chunk: left by a killed run)"
                                       : "");
    for (const auto& t : f.temporaries)
        std::printf("%s  %-34s %10s  (a temporary)\n", indent.c_str(), printable(fs::path(t).filename().string()).c_str(), "");
    for (const auto& o : f.others)
        std::printf("%s  %-34s %10s  (not written by cubist)\n", indent.c_str(),
                    printable(fs::path(o).filename().string()).c_str(), "");
    std::printf("%s  total %s in %s\n", indent.c_str(), formatBytes(double(f.bytes)).c_str(),
                plural(f.files.size(), "file", "files").c_str());
}

void listInput(const std::string& input)
{
    const auto where = analysis::locateCache(input);
    const auto folders = analysis::cacheFoldersOf(input);
    if (folders.empty()) {
        std::printf("no cache of %s (it would be in %s: %s)\n", printable(input).c_str(), printable(where.dir).c_str(),
                    where.reason.c_str());
        return;
    }
    std::printf("cache of %s: %s (%s)\n", printable(input).c_str(), printable(where.dir).c_str(), where.reason.c_str());
    std::uint64_t total = 0;
    for (const auto& f : folders) {
        printFolder(f, "");
        total += f.bytes;
    }
    if (folders.size() > 1) std::printf("total %s in %s\n", formatBytes(double(total)).c_str(), plural(folders.size(), "folder", "folders").c_str());
}

void listRoot()
{
    const std::string root = analysis::managedCacheRoot();
    if (root.empty()) throw IoError("no cache root: none given (--cache-dir, CUBIST_CACHE_DIR) and neither XDG_CACHE_HOME nor HOME is set");
    std::printf("cache root %s (%s; %s)\n", printable(root).c_str(), rootWords().c_str(), capWords().c_str());
    std::vector<std::string> skipped;
    const auto folders = analysis::cacheFoldersIn(root, &skipped);
    std::uint64_t total = 0;
    for (const auto& f : folders) {
        printFolder(f, "  ");
        total += f.bytes;
    }
    for (const auto& s : skipped) std::printf("  %s\n", printable(s).c_str());
    std::printf("total %s in %s\n", formatBytes(double(total)).c_str(), plural(folders.size(), "folder", "folders").c_str());
}

void report(const analysis::CacheFolderInfo& f, const analysis::ClearReport& r)
{
    std::printf("removed %s (%s) from %s%s\n", plural(std::size_t(r.files), "file", "files").c_str(),
                formatBytes(double(r.bytes)).c_str(), printable(f.dir).c_str(),
                r.folderRemoved ? ", and the folder" : "");
    for (const auto& k : r.kept) std::cerr << "cubist: note: kept " << printable(k) << "\n";
}

void clearInput(const std::string& input)
{
    const auto folders = analysis::cacheFoldersOf(input);
    if (folders.empty()) {
        std::printf("nothing cached for %s\n", printable(input).c_str());
        return;
    }
    // Every folder checked before anything is removed: one that is not a cache stops it all.
    for (const auto& f : folders) {
        if (f.link)
            throw ValueError(printable(f.dir) + ": a symbolic link, not followed (expected a cubist cache folder); nothing removed");
        if (!f.cubist)
            throw ValueError(printable(f.dir) + ": not a cubist cache folder (it holds none of the files cubist writes: "
                             "CACHEDIR.TAG, GROUP-KEY.vdb, KIND-KEY.cbs, importance.vdb, orientation.vdb, flow.vdb); nothing removed");
    }
    for (const auto& f : folders) report(f, analysis::clearCacheFolder(f.dir));
}

void clearRoot()
{
    const std::string root = analysis::managedCacheRoot();
    if (root.empty()) throw IoError("no cache root: none given (--cache-dir, CUBIST_CACHE_DIR) and neither XDG_CACHE_HOME nor HOME is set");
    std::error_code ec;
    if (!fs::exists(root, ec)) {
        std::printf("nothing cached in %s\n", printable(root).c_str());
        return;
    }
    if (!fs::is_directory(root, ec)) throw ValueError(printable(root) + ": not a folder (expected a cubist cache root)");
    std::vector<std::string> skipped;
    const auto folders = analysis::cacheFoldersIn(root, &skipped);
    if (folders.empty()) {
        if (!skipped.empty())
            throw ValueError(printable(root) + ": not a cubist cache root (no input folder NAME-HASH holding cubist's "
                             "files in it; " + plural(skipped.size(), "entry", "entries") + " of something else); nothing removed");
        std::printf("nothing cached in %s\n", printable(root).c_str());
        return;
    }
    std::uint64_t bytes = 0;
    int files = 0;
    for (const auto& f : folders) {
        const auto r = analysis::clearCacheFolder(f.dir);
        report(f, r);
        bytes += r.bytes;
        files += r.files;
    }
    for (const auto& s : skipped) std::cerr << "cubist: note: left " << printable(s) << "\n";
    std::printf("removed %s (%s) from %s\n", plural(std::size_t(files), "file", "files").c_str(),
                formatBytes(double(bytes)).c_str(), printable(root).c_str());
}

} // namespace

void addCache(CLI::App& app, bool run)
{
    auto* c = app.add_subcommand("cache", "List or clear the caches of derived fields and solids");
    c->require_subcommand(1);
    auto listed = std::make_shared<std::string>();
    auto* list = c->add_subcommand("list", "The cache folder(s) of INPUT, or of the cache root: each file with its size and last use, and the total");
    list->add_option("input", *listed, "the input whose caches to list (default: the cache root's folders)");
    // The callbacks own what the options write: a probe (run false) keeps them and does nothing.
    list->callback([listed, run] {
        if (run) listed->empty() ? listRoot() : listInput(*listed);
    });
    auto cleared = std::make_shared<std::string>();
    auto* clear = c->add_subcommand("clear", "Remove the cache files of INPUT, or of the cache root (only files cubist writes)");
    clear->add_option("input", *cleared, "the input whose caches to remove (default: every input folder of the cache root)");
    clear->callback([cleared, run] {
        if (run) cleared->empty() ? clearRoot() : clearInput(*cleared);
    });
}

} // namespace cubist::app
