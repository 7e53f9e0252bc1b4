#pragma once
// Whole-file input and atomic output.
//
// Input: MappedFile maps a file read-only (page-cache speed, no copy); a FIFO, pipe or device is
// read into memory instead. Output: AtomicFile writes to
// a temporary name in the destination's directory and renames it over the destination on
// commit(); a failed or interrupted run leaves any previous output intact and no half-written file.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <span>
#include <string>
#include <string_view>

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

class AtomicFile {
 public:
  /// Opens a temporary file beside `destination` (creating missing parent directories).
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
  const std::filesystem::path& temp_path() const { return temp_; }

 private:
  std::filesystem::path destination_;
  std::filesystem::path temp_;
  int fd_ = -1;
  int slot_ = -1;  // entry in the table of pending temp files (for signal-time cleanup)
  bool committed_ = false;
  static std::string fmt_temp_name(const std::filesystem::path& destination);
};

/// Writes `contents` to `destination` atomically.
void write_file_atomic(const std::filesystem::path& destination, std::string_view contents);

/// Removes every temporary file that an AtomicFile of this process still holds open, and every
/// staging folder of an uncommitted OutputSet (with its contents). Safe to call from a signal handler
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
/// the user keeps in DIR stays): a folder of the set that also holds files the manifest does not
/// list is updated file by file instead of exchanged, keeping those files. An existing file that
/// the new set overwrites (e.g. plan.json from a version before manifests) is replaced, as a
/// plain write would. A commit that fails half-way undoes the renames it made and throws Error.
///
/// Not thread-safe; one OutputSet per folder at a time (two concurrent runs into the same folder
/// each leave a complete set, the later commit wins).
class OutputSet {
 public:
  /// Creates DIR when missing and the staging folder inside it. Removes staging folders that
  /// runs killed with SIGKILL left behind (their process is gone).
  explicit OutputSet(const std::filesystem::path& dir);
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
};

}  // namespace cleanpath
