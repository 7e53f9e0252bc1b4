#pragma once
// Whole-file input and atomic output.
//
// Input: MappedFile maps a file read-only (page-cache speed, no copy). Output: AtomicFile writes to
// a temporary name in the destination's directory and renames it over the destination on
// commit(); a failed or interrupted run leaves any previous output intact and no half-written file.

#include <cstddef>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>

namespace cleanpath {

class MappedFile {
 public:
  /// Maps `path`; throws Error naming the file when it cannot be opened or is a directory.
  explicit MappedFile(const std::filesystem::path& path);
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

/// Removes every temporary file that an AtomicFile of this process still holds open. Safe to call
/// from a signal handler (uses only unlink on pre-built paths).
void remove_pending_temp_files() noexcept;

}  // namespace cleanpath
