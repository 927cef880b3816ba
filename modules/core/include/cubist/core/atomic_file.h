#pragma once
// Atomic outputs: write to a temporary file beside the target, rename into place on commit.
// A failed or interrupted run leaves no partial output and never touches the target.
#include <string>
#include <deque>
#include <vector>

namespace cubist {

/// One output file. tempPath() is a sibling of the target with the same extension (writers
/// such as OpenCV's pick the container from it). Missing parent folders are created, and
/// removed again if nothing is committed. Not thread-safe; one writer per object.
class AtomicFile {
public:
    /// Throws IoError naming the path when its folder cannot be created or written.
    explicit AtomicFile(std::string target);
    ~AtomicFile();
    AtomicFile(AtomicFile&&) noexcept;
    AtomicFile& operator=(AtomicFile&&) = delete;
    AtomicFile(const AtomicFile&) = delete;

    const std::string& target() const { return mTarget; }
    const std::string& tempPath() const { return mTemp; }
    /// Writes bytes to the temporary file (replacing what it held).
    void writeBytes(const void* data, std::size_t size);
    /// Renames the temporary file onto the target. Throws IoError if the temp file is missing.
    void commit();
    bool committed() const { return mCommitted; }

private:
    std::string mTarget, mTemp;
    std::vector<std::string> mCreatedDirs;
    bool mCommitted = false;
};

/// A set of outputs committed together (a frame sequence): either all appear or none.
class AtomicFileSet {
public:
    AtomicFileSet() = default;
    /// Removes uncommitted files last-added first, so that folders empty out before the
    /// file that created them is destroyed.
    ~AtomicFileSet();
    AtomicFileSet(const AtomicFileSet&) = delete;
    AtomicFileSet& operator=(const AtomicFileSet&) = delete;
    AtomicFile& add(std::string target);
    void commit();
    std::size_t size() const { return mFiles.size(); }
    std::deque<AtomicFile>::iterator begin() { return mFiles.begin(); }
    std::deque<AtomicFile>::iterator end() { return mFiles.end(); }

private:
    std::deque<AtomicFile> mFiles; // deque: references from add() stay valid
};

/// Throws ValueError when `output` names the same file as any of `inputs` (inputs are never
/// overwritten), also through links.
void ensureNotAnInput(const std::string& output, const std::vector<std::string>& inputs);

} // namespace cubist
