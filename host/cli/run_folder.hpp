// A run folder's life (DIR of `gladius train --out DIR`, DESIGN.md section 13): one process at a
// time holds it through a lock file, an earlier run's files are removed only on --force, and
// temporaries left by a killed write are cleared before a run starts.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace gladius::cli {

// Holds DIR/gladius.lock for its lifetime: an exclusive flock(2) on the file, which the kernel
// drops when the process ends in any way, and the holder's pid and host inside it for the
// message another process gets. The file is removed on destruction.
class RunFolderLock {
 public:
  // Creates `dir` when missing and takes its lock. Throws std::runtime_error naming the folder
  // and the holder when a running process holds it. A lock file left by a process that has ended
  // is taken over, saying so on stdout. `flag` names the option that chose the folder;
  // `file_name` lets processes that share a folder each lock their own part of it (a sweep's
  // shards).
  RunFolderLock(const std::filesystem::path& dir, const std::string& flag,
                const std::string& file_name = kFileName);
  ~RunFolderLock();
  RunFolderLock(const RunFolderLock&) = delete;
  RunFolderLock& operator=(const RunFolderLock&) = delete;

  static constexpr const char* kFileName = "gladius.lock";

 private:
  std::filesystem::path file_;
  int fd_ = -1;
};

// Whether `name` is a file `gladius train` writes: checkpoint-<iteration>.gckpt, metrics.csv,
// metrics.jsonl, run.json, or a "<one of those>.tmp.<pid>" temporary of its atomic writes.
bool is_train_output(const std::string& name);

// Whether `dir` holds the checkpoints or metrics of an earlier run.
bool holds_train_run(const std::filesystem::path& dir);

// Removes every file of an earlier run (is_train_output), so that `gladius q` and `gladius eval`
// never load an older run's checkpoint from a folder that --force reused. Returns the count.
std::size_t remove_train_outputs(const std::filesystem::path& dir);

// Removes the "<file>.tmp.<pid>" temporaries in `dir` (write_file_atomically's) that a process
// killed while writing left behind; the caller holds the folder's lock, so no write of another
// process is under way. Says so on stdout for each, with its size. Returns the files removed.
std::vector<std::filesystem::path> remove_stale_temporaries(const std::filesystem::path& dir);

}  // namespace gladius::cli
