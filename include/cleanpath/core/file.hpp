#pragma once
// Whole-file input and atomic output.
//
// Input: MappedFile maps a file read-only (page-cache speed, no copy); a FIFO, pipe or device is
// read into memory instead. Output: AtomicFile writes to
// a temporary name in the destination's directory and renames it over the destination on
// commit(); a failed or interrupted run leaves any previous output intact and no half-written file.
// Outputs never replace what is not ours (issue 15): a device or FIFO is written through, a
// symbolic link is followed to its target, an output that is one of the command's inputs is refused.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace cleanpath {

class MappedFile {
 public:
  /// Maps `path`; throws Error naming the file when it cannot be opened or is a directory. A path
  /// that is not a regular file (a FIFO, /dev/stdin from a pipe, a character device) has no size
  /// to map: it is read to its end into memory, and an Error once more than `max_stream_bytes`
  /// arrive (the readers derive the bound from their point limit, see cloud/io.hpp).
  explicit MappedFile(const std::filesystem::path& path,
                      std::uint64_t max_stream_bytes = std::numeric_limits<std::uint64_t>::max());
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  std::span<const char> bytes() const { return {data_, size_}; }
  std::string_view view() const { return {data_, size_}; }
  std::size_t size() const { return size_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  const char* data_ = nullptr;
  std::size_t size_ = 0;
  void* map_ = nullptr;
};

/// What `destination` is, in the terms of an output:
/// - a regular file or nothing: written atomically (below);
/// - a symbolic link (or a chain of them): followed; its target is what is written (atomically,
///   the temporary beside the target), the link itself stays; a dangling link creates its target;
/// - a FIFO or a character device (/dev/null, /dev/stdout on a terminal or pipe): written through,
///   as a shell's `>` would (not atomic: a reader sees the bytes as they come; nothing is renamed);
/// - a directory, a block device, a socket: refused (Error), nothing is created;
/// - a file this process read as an input (the same device and inode, see note_input): refused.
/// The temporary is `.cleanpath.tmp-PID-N` in the destination's folder: short and of fixed length,
/// so that any legal file name (up to NAME_MAX) works as an output.
class AtomicFile {
 public:
  /// Opens a temporary file beside `destination` (creating missing parent directories), or the
  /// device or FIFO itself (see above).
  explicit AtomicFile(const std::filesystem::path& destination);
  /// Removes the temporary file unless commit() succeeded.
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(const void* data, std::size_t n);
  void write(std::string_view s) { write(s.data(), s.size()); }
  /// Flushes, fsyncs nothing (speed; the rename is atomic), closes and renames over the destination.
  void commit();

  const std::filesystem::path& destination() const { return destination_; }
  /// The temporary file (empty when writing through to a device or FIFO).
  const std::filesystem::path& temp_path() const { return temp_; }
  /// True when the destination is a device or FIFO written directly.
  bool writes_through() const { return through_; }

 private:
  std::filesystem::path destination_;
  std::filesystem::path target_;  // destination_ with its symbolic links followed: what the rename replaces
  std::filesystem::path temp_;
  bool through_ = false;
  int fd_ = -1;
  int slot_ = -1;  // entry in the table of pending temp files (for signal-time cleanup)
  bool committed_ = false;
  static std::string fmt_temp_name(const std::filesystem::path& destination);
};

/// Writes `contents` to `destination` atomically.
void write_file_atomic(const std::filesystem::path& destination, std::string_view contents);

/// An input of a command, for the checks that no output replaces it.
struct InputFile {
  std::filesystem::path path;
  std::string role;  ///< "scan", "job file", "calibration file", ...
};

/// Records `path` (when it exists) as an input of this process: no AtomicFile may replace it and no
/// OutputSet may replace or remove it. Thread-safe.
void note_input(const std::filesystem::path& path);
/// From now on MappedFile records every file it maps (note_input) as well: for a process that is
/// one command (the CLI turns it on), so that no output of the command can replace what it read.
/// Off by default: a library user or a test may read a file and then rewrite it.
void note_mapped_inputs(bool on);

/// Before any work: throws Error(output, "output 'OUT' is the input ROLE ...") when `output` is the
/// same file as one of `inputs` (same device and inode, through symbolic links and hard links),
/// and records the inputs (note_input). Inputs that do not exist are ignored (their reader reports them).
void check_output_is_not_input(const std::filesystem::path& output, const std::vector<InputFile>& inputs);

/// An output folder held for one run (issue 15): refuses before any work what would make the run
/// fail or replace what is not ours, and keeps a second cleanpath run out of the folder.
///
/// The constructor, before the command's first expensive stage: DIR must be a folder or absent
/// (then it is created, and removed again at the end of a run that leaves it empty); DIR is locked
/// (flock on DIR itself, so no lock file; the kernel releases it when the process ends however it
/// ends, so a killed run never leaves a stale lock) or Error "is in use by another cleanpath run
/// (pid N)"; every output `names` lists ("plan.json"; "rapid/" for a folder) must not be a file,
/// folder, link, device or FIFO that the previous set (its manifest) did not write and that the new
/// one could not replace (a file where the folder rapid/ goes, a folder where plan.json goes, any
/// link or special file), and must not be one of `inputs` (check_output_is_not_input). The lock is
/// held until the object is destroyed: construct it before the OutputSet and destroy it after the
/// commit.
class OutputFolder {
 public:
  OutputFolder(const std::filesystem::path& dir, const std::vector<std::string>& names,
               const std::vector<InputFile>& inputs);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;
  const std::filesystem::path& dir() const { return dir_; }

 private:
  void release() noexcept;
  std::filesystem::path dir_;
  int fd_ = -1;
  int slot_ = -1;  // a folder this run created: removed at the end (and on SIGINT/SIGTERM) when empty
};

/// Removes every temporary file that an AtomicFile of this process still holds open, every
/// staging folder of an uncommitted OutputSet (with its contents), and an output folder this run
/// created when it is empty. Safe to call from a signal handler
/// (only unlink/openat/getdents64/rmdir on pre-built paths, nothing allocated).
void remove_pending_temp_files() noexcept;

/// For the SIGINT/SIGTERM handler, called first: true while an OutputSet is swapping its set into
/// place (a few renames, microseconds); the handler must then return at once, and the commit
/// raises the signal again as soon as the swap is complete, so that an interrupted run leaves the
/// old set or the new set, never a mix. Otherwise it marks the process as ending (a commit that has
/// not begun its swap will not begin it) and returns false: the handler cleans up and exits.
bool defer_termination_signal(int sig) noexcept;

/// All-or-nothing outputs (issue 14): the set of files a command writes into a folder replaces the
/// set the previous run wrote there, as a whole.
///
/// Every output is written into a staging folder inside DIR (`.cleanpath-set.tmp-PID-N`,
/// registered for signal-time removal before it is created), through path() or write(), with
/// AtomicFile as usual. commit() then swaps the staged entries into DIR: each top-level entry
/// (a file, or a folder such as rapid/) replaces the old one with one rename, or one
/// renameat2(RENAME_EXCHANGE) when it exists, so a reader sees a folder's old or new contents,
/// never a mix of modules; files of the previous set that this one does not contain are moved
/// out (a program folder no longer produced disappears, and so does a module no longer produced,
/// because its whole folder is exchanged). SIGINT/SIGTERM during the swap is deferred until it is
/// complete (defer_termination_signal); before the swap the staging folder is simply removed.
///
/// What belongs to the previous set is what its manifest lists: DIR/.cleanpath-outputs, one
/// relative path a line, written by each commit. Nothing else in DIR is moved or removed (a scan
/// the user keeps in DIR stays), and neither is a file this run read (note_input: `plan OUT/scan.ply
/// -o OUT` keeps its scan, which becomes a file the set does not own; a new output over an input is
/// refused): a folder of the set that also holds files the manifest does not
/// list is updated file by file instead of exchanged, keeping those files. An existing file that
/// the new set overwrites (e.g. plan.json from a version before manifests) is replaced, as a
/// plain write would. A commit that fails half-way undoes the renames it made and throws Error.
///
/// A link, device or FIFO where the new set puts a file is refused (Error), never renamed over.
///
/// Not thread-safe; one OutputSet per folder at a time: commands hold an OutputFolder, which
/// refuses a second concurrent run (without one, two runs each leave a complete set, the later
/// commit wins).
class OutputSet {
 public:
  /// Creates DIR when missing and the staging folder inside it. Removes staging folders that
  /// runs killed with SIGKILL left behind (their process is gone). With `keep_previous` the
  /// previous set's files that this one does not write stay (and stay in the manifest): for a
  /// command whose few outputs join a folder another command's set lives in (`segment`).
  explicit OutputSet(const std::filesystem::path& dir, bool keep_previous = false);
  /// Without commit(): removes the staging folder and its contents; DIR is untouched.
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;

  /// Where to write `relative` (e.g. "plan.json", "rapid/cleanpath.mod") for it to become
  /// DIR/relative on commit; creates its parent folders in the staging folder. Throws Error for an
  /// absolute path, "..", an empty name or the manifest's name.
  std::filesystem::path path(const std::filesystem::path& relative);
  /// write_file_atomic(path(relative), contents).
  void write(const std::filesystem::path& relative, std::string_view contents);
  /// Swaps the staged set into DIR (see above), writes the manifest, removes the staging folder.
  void commit();

  const std::filesystem::path& dir() const { return dir_; }
  const std::filesystem::path& staging() const { return stage_; }

  /// The manifest's file name in DIR.
  static constexpr const char* kManifest = ".cleanpath-outputs";

 private:
  std::filesystem::path dir_;
  std::filesystem::path stage_;
  int slot_ = -1;
  bool committed_ = false;
  bool keep_previous_ = false;
};

}  // namespace cleanpath
