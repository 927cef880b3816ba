#pragma once
// Temporaries that must not outlive a run: AtomicFile registers its temporary file and the
// folders it created here; an interrupted run (SIGINT, SIGTERM, SIGHUP) removes them before it
// exits, and a run after a kill -9 removes the temporaries of processes that are gone.
#include <string>
#include <system_error>

namespace cubist {

/// Blocks SIGINT, SIGTERM and SIGHUP in the calling thread (and so in every thread it starts
/// later) and starts a thread that waits for them. On one it removes every registered
/// temporary, prints "cubist: error: interrupted by SIGINT (temporary files removed)" and
/// exits with 128 + the signal number (130, 143, 129). Call first thing in main(), before any
/// other thread exists. Idempotent.
void installInterruptCleanup();

/// A temporary file, or a folder created for outputs (removed only if empty), that the
/// interrupt handler removes. Thread-safe.
void registerTemporary(const std::string& path, bool folder = false);
/// Creates the folder `path` (its parent must exist) and registers it as registerTemporary
/// does, both under the registry's lock, so that an interrupt's cleanup either finds it
/// registered or it is never made (the cleanup holds the lock until the process exits).
/// Returns false, registering nothing, when it exists already (ec clear) or cannot be made
/// (ec set). Thread-safe.
bool createTemporaryFolder(const std::string& path, std::error_code& ec);
/// Forgets a registered path (committed, or removed by its owner). Thread-safe.
void unregisterTemporary(const std::string& path);

/// Removes the files ".NAME.cubist-tmp-PID-N.EXT" in `dir` whose PID is no longer a running
/// process (left by a kill -9). Returns how many were removed. Other files are never touched.
int removeStaleTemporaries(const std::string& dir);

/// The marker every temporary's name contains: ".cubist-tmp-".
inline const char* temporaryMarker() { return ".cubist-tmp-"; }

} // namespace cubist
