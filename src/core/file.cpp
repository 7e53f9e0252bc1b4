#include "cleanpath/core/file.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <optional>
#include <set>
#include <vector>

#include <fmt/format.h>

#include "cleanpath/core/error.hpp"

namespace cleanpath {
namespace fs = std::filesystem;

namespace {
std::string errno_text() { return std::strerror(errno); }

// Pending temp paths, kept in a fixed table so a signal handler can unlink them without allocating.
constexpr std::size_t kMaxPending = 64;
constexpr std::size_t kMaxPath = 4096;
// A slot is claimed (free -> writing) before its path is copied in and published (-> ready) after,
// so neither a second thread nor the signal handler ever sees a half-written path.
// kReadyDir: a staging folder, removed with its contents.
// kReadyEmptyDir: an output folder this run created, removed (rmdir) only when empty.
enum : int { kFree = 0, kWriting = 1, kReady = 2, kReadyDir = 3, kReadyEmptyDir = 4 };
struct PendingSlot {
  std::atomic<int> state{kFree};
  char path[kMaxPath];
};
std::array<PendingSlot, kMaxPending> g_pending;

int claim_pending(const fs::path& p, int ready = kReady) {
  const std::string s = p.string();
  if (s.size() >= kMaxPath) return -1;
  for (std::size_t i = 0; i < kMaxPending; ++i) {
    int expected = kFree;
    if (g_pending[i].state.compare_exchange_strong(expected, kWriting)) {
      std::memcpy(g_pending[i].path, s.c_str(), s.size() + 1);
      g_pending[i].state.store(ready);
      return static_cast<int>(i);
    }
  }
  return -1;
}
void release_pending(int slot) {
  if (slot >= 0) g_pending[static_cast<std::size_t>(slot)].state.store(kFree);
}
std::atomic<unsigned> g_counter{0};

// Removes `name` (relative to the folder `parent_fd`) and, when it is a folder, everything in it.
// Async-signal-safe: unlinkat, openat, getdents64, close only, fixed buffers on the stack.
void remove_tree_at(int parent_fd, const char* name, int depth) noexcept {
  if (::unlinkat(parent_fd, name, 0) == 0 || errno == ENOENT) return;
  if (depth > 12) return;  // our staging folders are 3 deep
  const int fd = ::openat(parent_fd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) return;
  struct Dirent64 {  // the kernel's linux_dirent64
    std::uint64_t d_ino;
    std::int64_t d_off;
    unsigned short d_reclen;
    unsigned char d_type;
    char d_name[1];
  };
  alignas(8) char buf[2048];
  // Entries removed while the folder is read may make the listing skip others: read again from the
  // start until a pass finds nothing left to remove.
  for (int pass = 0; pass < 64; ++pass) {
    ::lseek(fd, 0, SEEK_SET);
    bool removed = false;
    for (;;) {
      const long n = ::syscall(SYS_getdents64, fd, buf, sizeof buf);
      if (n <= 0) break;
      for (long off = 0; off < n;) {
        const auto* d = reinterpret_cast<const Dirent64*>(buf + off);
        off += d->d_reclen;
        if (d->d_name[0] == '.' && (d->d_name[1] == 0 || (d->d_name[1] == '.' && d->d_name[2] == 0))) continue;
        remove_tree_at(fd, d->d_name, depth + 1);
        removed = true;
      }
    }
    if (!removed) break;
  }
  ::close(fd);
  ::unlinkat(parent_fd, name, AT_REMOVEDIR);
}

// The inputs of this process (note_input): no output may replace them.
struct InputId {
  dev_t dev;
  ino_t ino;
  std::string path;
};
std::mutex g_inputs_mu;
std::vector<InputId> g_inputs;
std::atomic<bool> g_note_mapped{false};

void note_input_stat(const struct stat& st, const fs::path& path) {
  const std::lock_guard<std::mutex> lock(g_inputs_mu);
  for (const InputId& i : g_inputs)
    if (i.dev == st.st_dev && i.ino == st.st_ino) return;
  g_inputs.push_back({st.st_dev, st.st_ino, path.string()});
}

/// The recorded input that `path` (following links) is, if any.
std::optional<std::string> input_at(const fs::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return std::nullopt;
  const std::lock_guard<std::mutex> lock(g_inputs_mu);
  for (const InputId& i : g_inputs)
    if (i.dev == st.st_dev && i.ino == st.st_ino) return i.path;
  return std::nullopt;
}

/// `p` with its symbolic links followed (a dangling link: the path it points to). Error for a loop.
fs::path follow_links(const fs::path& p) {
  fs::path cur = p;
  for (int hops = 0; hops < 40; ++hops) {
    struct stat st {};
    if (::lstat(cur.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return cur;
    if (::stat(cur.c_str(), &st) == 0) {
      // The target exists: its real path (resolves /proc/self/fd/N links to pipes too: those are
      // not regular files and are opened through the link, see AtomicFile).
      if (!S_ISREG(st.st_mode)) return cur;
      std::error_code ec;
      const fs::path c = fs::canonical(cur, ec);
      return ec ? cur : c;
    }
    std::error_code ec;
    const fs::path t = fs::read_symlink(cur, ec);
    if (ec) return cur;
    cur = t.is_absolute() ? t : cur.parent_path() / t;
  }
  fail(p, "too many levels of symbolic links");
}

const char* special_kind(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISSOCK(m)) return "a socket";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISLNK(m)) return "a symbolic link";
  return "not a regular file";
}

// OutputSet swaps and termination signals (defer_termination_signal).
enum : int { kIdle = 0, kSwapping = 1, kEnding = 2 };
std::atomic<int> g_swap_state{kIdle};
std::atomic<int> g_deferred_signal{0};
}  // namespace

MappedFile::MappedFile(const fs::path& path, std::uint64_t max_stream_bytes) : path_(path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail(path, "cannot open: " + errno_text());
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const std::string why = errno_text();
    ::close(fd);
    fail(path, "cannot stat: " + why);
  }
  if (S_ISDIR(st.st_mode)) {
    ::close(fd);
    fail(path, "is a directory, not a file");
  }
  if (g_note_mapped) note_input_stat(st, path);  // no output of this command may replace it
  if (!S_ISREG(st.st_mode)) {
    // A FIFO, a pipe (/dev/stdin), a character device: no size to map. Read it to its end into
    // anonymous memory, grown by mremap, so that the destructor's munmap frees it as it frees a
    // file's mapping.
    std::size_t cap = std::size_t{1} << 16, n = 0;
    void* m = ::mmap(nullptr, cap, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED) {
      const std::string why = errno_text();
      ::close(fd);
      fail(path, "cannot read: " + why);
    }
    const auto give_up = [&](const std::string& why) {
      ::munmap(m, cap);
      ::close(fd);
      fail(path, why);
    };
    for (;;) {
      if (n == cap) {
        void* grown = ::mremap(m, cap, 2 * cap, MREMAP_MAYMOVE);
        if (grown == MAP_FAILED) give_up(fmt::format("cannot read past {} bytes: {}", n, errno_text()));
        m = grown;
        cap *= 2;
      }
      const ssize_t r = ::read(fd, static_cast<char*>(m) + n, cap - n);
      if (r < 0) {
        if (errno == EINTR) continue;
        give_up("cannot read: " + errno_text());
      }
      if (r == 0) break;
      n += static_cast<std::size_t>(r);
      if (n > max_stream_bytes)
        give_up(fmt::format("not a regular file, and it sends more than {} bytes, the most read from a pipe "
                            "or device for this input's point limit (--max-points)",
                            max_stream_bytes));
    }
    ::close(fd);
    const std::size_t page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
    const std::size_t used = (n + page - 1) / page * page;
    if (used < cap) ::munmap(static_cast<char*>(m) + used, cap - used);  // keep what the destructor frees
    if (n == 0) return;                                                   // empty: nothing mapped
    ::mprotect(m, n, PROT_READ);
    map_ = m;
    data_ = static_cast<const char*>(m);
    size_ = n;
    return;
  }
  size_ = static_cast<std::size_t>(st.st_size);
  if (size_ > 0) {
    void* m = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
    if (m == MAP_FAILED) {
      const std::string why = errno_text();
      ::close(fd);
      fail(path, "cannot map: " + why);
    }
    ::madvise(m, size_, MADV_SEQUENTIAL);
    map_ = m;
    data_ = static_cast<const char*>(m);
  }
  ::close(fd);
}

MappedFile::~MappedFile() {
  if (map_) ::munmap(map_, size_);
}

AtomicFile::AtomicFile(const fs::path& destination) : destination_(destination) {
  target_ = follow_links(destination);
  if (const auto in = input_at(target_))
    fail(destination, *in == destination.string() ? "output is an input of this command: refusing to overwrite it"
                                                  : fmt::format("output is the input '{}': refusing to overwrite it", *in));
  struct stat st {};
  if (::stat(target_.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    if (S_ISDIR(st.st_mode)) fail(destination, "is a directory, cannot write a file there");
    if (!S_ISFIFO(st.st_mode) && !S_ISCHR(st.st_mode))
      fail(destination, fmt::format("is {}: cleanpath writes regular files, FIFOs and character devices only",
                                    special_kind(st.st_mode)));
    // A FIFO or a device (/dev/null, a terminal, a pipe behind /dev/stdout): written through, never
    // renamed over (that would replace the device node with a file).
    fd_ = ::open(destination.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY);
    if (fd_ < 0) fail(destination, "cannot open for writing: " + errno_text());
    through_ = true;
    return;
  }
  std::error_code ec;
  const fs::path parent = target_.has_parent_path() ? target_.parent_path() : fs::path(".");
  fs::create_directories(parent, ec);
  temp_ = parent / fmt_temp_name(target_);
  // Registered before it exists: a signal between open() and registration would leave the file.
  slot_ = claim_pending(temp_);
  fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    const std::string why = errno_text();
    release_pending(slot_);
    slot_ = -1;
    fail(destination, "cannot create output file: " + why);
  }
}

std::string AtomicFile::fmt_temp_name(const fs::path&) {
  // Short and of fixed length (at most 35 characters), whatever the destination's name: a
  // destination name of up to NAME_MAX characters must work (`.NAME.tmp-PID-N` did not above 236).
  return fmt::format(".cleanpath.tmp-{}-{}", ::getpid(), g_counter.fetch_add(1));
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_ && !through_) ::unlink(temp_.c_str());
  release_pending(slot_);
}

void AtomicFile::write(const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd_, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      fail(destination_, "cannot write: " + errno_text());
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
}

void AtomicFile::commit() {
  if (::close(fd_) != 0) {
    fd_ = -1;
    fail(destination_, "cannot close: " + errno_text());
  }
  fd_ = -1;
  if (through_) {
    committed_ = true;
    return;
  }
  if (::rename(temp_.c_str(), target_.c_str()) != 0)
    fail(destination_, "cannot rename temporary file into place: " + errno_text());
  committed_ = true;
}

void write_file_atomic(const fs::path& destination, std::string_view contents) {
  AtomicFile f(destination);
  f.write(contents);
  f.commit();
}

void note_mapped_inputs(bool on) { g_note_mapped = on; }

void note_input(const fs::path& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) note_input_stat(st, path);
}

void check_output_is_not_input(const fs::path& output, const std::vector<InputFile>& inputs) {
  struct stat os {};
  const bool exists = ::stat(output.c_str(), &os) == 0;
  for (const InputFile& in : inputs) {
    if (in.path.empty()) continue;
    struct stat is {};
    if (::stat(in.path.c_str(), &is) != 0) continue;
    note_input_stat(is, in.path);
    if (exists && os.st_dev == is.st_dev && os.st_ino == is.st_ino)
      fail(output, in.path == output ? fmt::format("output '{}' is the input {}: refusing to overwrite it", output.string(), in.role)
                                     : fmt::format("output '{}' is the input {} '{}' (the same file): refusing to overwrite it",
                                                   output.string(), in.role, in.path.string()));
  }
}

void remove_pending_temp_files() noexcept {
  for (auto& slot : g_pending)
    if (slot.state.load() == kReady) ::unlink(slot.path);
  for (auto& slot : g_pending)
    if (slot.state.load() == kReadyDir) remove_tree_at(AT_FDCWD, slot.path, 0);
  for (auto& slot : g_pending)
    if (slot.state.load() == kReadyEmptyDir) ::rmdir(slot.path);
}

bool defer_termination_signal(int sig) noexcept {
  int expected = kIdle;
  if (g_swap_state.compare_exchange_strong(expected, kEnding)) return false;
  if (expected == kSwapping) {
    g_deferred_signal.store(sig);
    return true;
  }
  return false;  // a second signal while ending
}

// ---- OutputSet ----
namespace {
constexpr std::string_view kStagePrefix = ".cleanpath-set.tmp-";
constexpr const char* kRetired = ".cleanpath-retired";  // inside the staging folder: old entries moved out

/// `rel` as a checked relative path ("a/b"), or empty when it is not one an output set may hold.
std::string clean_relative(const fs::path& rel) {
  if (rel.empty() || rel.is_absolute()) return {};
  const fs::path n = rel.lexically_normal();
  std::string out;
  for (const fs::path& part : n) {
    const std::string p = part.string();
    if (p.empty() || p == "." || p == ".." || p.rfind(".cleanpath", 0) == 0) return {};
    out += (out.empty() ? "" : "/") + p;
  }
  return out;
}

fs::file_status status_of(const fs::path& p) {
  std::error_code ec;
  return fs::symlink_status(p, ec);
}

/// The renames of one commit, undone in reverse order when a later one fails.
class Journal {
 public:
  void rename(const fs::path& from, const fs::path& to) {
    if (::rename(from.c_str(), to.c_str()) != 0) fail(to, "cannot move the new output into place: " + errno_text());
    ops_.push_back({false, from, to});
  }
  /// Swaps two existing entries atomically (renameat2 RENAME_EXCHANGE); where the file system
  /// cannot, moves `b` to `parked` and `a` to `b` (two renames: a reader may miss `b` for an instant).
  void exchange(const fs::path& a, const fs::path& b, const fs::path& parked) {
    if (::renameat2(AT_FDCWD, a.c_str(), AT_FDCWD, b.c_str(), RENAME_EXCHANGE) == 0) {
      ops_.push_back({true, a, b});
      return;
    }
    if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP)
      fail(b, "cannot swap the new output into place: " + errno_text());
    std::error_code ec;
    fs::create_directories(parked.parent_path(), ec);
    rename(b, parked);
    rename(a, b);
  }
  void undo() noexcept {
    for (auto it = ops_.rbegin(); it != ops_.rend(); ++it) {
      if (it->exchange)
        ::renameat2(AT_FDCWD, it->a.c_str(), AT_FDCWD, it->b.c_str(), RENAME_EXCHANGE);
      else
        ::rename(it->b.c_str(), it->a.c_str());
    }
    ops_.clear();
  }

 private:
  struct Op {
    bool exchange;
    fs::path a, b;
  };
  std::vector<Op> ops_;
};

/// The swap of one commit: staged tree `stage`, destination `dir`, previous manifest `owned`.
class Swap {
 public:
  Swap(fs::path dir, fs::path stage, std::set<std::string> owned)
      : dir_(std::move(dir)), stage_(std::move(stage)), owned_(std::move(owned)) {}

  /// Puts the staged entry `rel` (a file or folder) in place of DIR/rel.
  void place(const std::string& rel) {
    const fs::path src = stage_ / rel, dst = dir_ / rel;
    const fs::file_status ss = status_of(src), ds = status_of(dst);
    if (!fs::exists(ds)) {
      journal_.rename(src, dst);
      return;
    }
    const bool sdir = fs::is_directory(ss), ddir = fs::is_directory(ds);
    if (struct stat ls {}; !ddir && ::lstat(dst.c_str(), &ls) == 0 && !S_ISREG(ls.st_mode))
      fail(dst, fmt::format("is {}: an output set writes regular files and does not replace it", special_kind(ls.st_mode)));
    if (!ddir && input_at(dst)) fail(dst, "output is an input of this run: refusing to overwrite it");
    if (!sdir && !ddir) {  // a file over a file: replaced, as a plain write would
      journal_.exchange(src, dst, retired(rel));
      return;
    }
    if (sdir && ddir) {
      if (all_owned(rel)) {
        journal_.exchange(src, dst, retired(rel));  // the whole folder at once: no mix of modules
        return;
      }
      // The folder also holds files no cleanpath run wrote: keep them, replace ours one by one.
      std::set<std::string> staged;
      for (const std::string& child : children(src)) {
        staged.insert(child);
        place(rel + "/" + child);
      }
      for (const std::string& child : children(dst))
        if (!staged.count(child) && owns_some(rel + "/" + child)) retire(rel + "/" + child);
      return;
    }
    if (!all_owned(rel))
      fail(dst, ddir ? "is a folder holding files cleanpath did not write: cannot put an output file there"
                     : "is a file cleanpath did not write: cannot put an output folder there");
    retire(rel);
    journal_.rename(src, dst);
  }

  /// Moves DIR/rel, an entry of the previous set that the new one lacks, out of DIR (a folder
  /// holding files of others keeps them: only ours go).
  void retire(const std::string& rel) {
    const fs::path dst = dir_ / rel;
    if (!fs::exists(status_of(dst))) return;
    if (all_owned(rel)) {
      const fs::path to = retired(rel);
      std::error_code ec;
      fs::create_directories(to.parent_path(), ec);
      journal_.rename(dst, to);
      return;
    }
    if (!fs::is_directory(status_of(dst))) return;  // a file not ours
    for (const std::string& child : children(dst))
      if (owns_some(rel + "/" + child)) retire(rel + "/" + child);
  }

  /// True when some file of the previous set is `rel` or lies under it.
  bool owns_some(const std::string& rel) const {
    const auto it = owned_.lower_bound(rel);
    return it != owned_.end() && (*it == rel || it->rfind(rel + "/", 0) == 0);
  }

  Journal& journal() { return journal_; }

 private:
  fs::path retired(const std::string& rel) const { return stage_ / kRetired / rel; }

  static std::vector<std::string> children(const fs::path& d) {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(d)) out.push_back(e.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
  }

  /// True when DIR/rel is a file of the previous set, or a folder holding only such files.
  bool all_owned(const std::string& rel) const {
    const fs::path p = dir_ / rel;
    if (!fs::is_directory(status_of(p))) return owned_.count(rel) > 0;
    std::error_code ec;
    for (fs::recursive_directory_iterator it(p, ec), end; !ec && it != end; it.increment(ec)) {
      if (it->is_directory() && !it->is_symlink()) continue;
      const std::string r = rel + "/" + it->path().lexically_relative(p).generic_string();
      if (!owned_.count(r)) return false;
    }
    return !ec;
  }

  fs::path dir_, stage_;
  std::set<std::string> owned_;
  Journal journal_;
};

/// The previous set: the manifest's lines that are clean relative paths (anything else is ignored,
/// so a damaged manifest can never name a file outside DIR).
std::set<std::string> read_manifest(const fs::path& file) {
  std::set<std::string> out;
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return out;
  std::string text;  // (read here, not mapped: MappedFile would record the manifest as an input)
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return out;
  char buf[65536];
  for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) != 0;) {
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    text.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  std::string_view v = text;
  while (!v.empty()) {
    const std::size_t nl = v.find('\n');
    const std::string_view line = v.substr(0, nl);
    v = nl == std::string_view::npos ? std::string_view() : v.substr(nl + 1);
    const std::string rel = clean_relative(fs::path(std::string(line)));
    if (!rel.empty() && rel == line) out.insert(rel);
  }
  return out;
}

/// Blocks the termination signals' clean-up while the swap runs (see defer_termination_signal).
struct SwapSection {
  SwapSection() {
    int expected = kIdle;
    if (!g_swap_state.compare_exchange_strong(expected, kSwapping))
      for (;;) ::pause();  // a signal handler is ending the process: the old set stays
  }
  ~SwapSection() {
    g_swap_state.store(kIdle);
    if (const int sig = g_deferred_signal.exchange(0)) std::raise(sig);
  }
};
}  // namespace

namespace {
/// The process holding a flock on the file `st` describes, from /proc/locks; 0 when unknown.
long flock_holder(const struct stat& st) {
  const int fd = ::open("/proc/locks", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 0;
  std::string text;
  char buf[8192];
  for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0;) text.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    const std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    long pid = 0;
    unsigned maj = 0, min = 0;
    unsigned long ino = 0;
    // "1: FLOCK  ADVISORY  WRITE 1234 08:01:5678 0 EOF" (waiters have "->" after the number).
    if (line.find("->") != std::string::npos || line.find("FLOCK") == std::string::npos) continue;
    if (std::sscanf(line.c_str(), "%*d: FLOCK %*s %*s %ld %x:%x:%lu", &pid, &maj, &min, &ino) == 4 &&
        ino == static_cast<unsigned long>(st.st_ino) && maj == major(st.st_dev) && min == minor(st.st_dev))
      return pid;
  }
  return 0;
}

const char* entry_kind(mode_t m) { return S_ISREG(m) ? "a file" : special_kind(m); }
}  // namespace

OutputFolder::OutputFolder(const fs::path& dir, const std::vector<std::string>& names, const std::vector<InputFile>& inputs)
    : dir_(dir.empty() ? fs::path(".") : dir) {
  try {
    struct stat st {};
    if (::stat(dir_.c_str(), &st) == 0) {
      if (!S_ISDIR(st.st_mode))
        fail(dir_, fmt::format("is {}, not a folder: the outputs go into a folder (give a folder, or a name that "
                               "does not exist yet)", entry_kind(st.st_mode)));
    } else if (errno == ENOENT || errno == ENOTDIR) {
      slot_ = claim_pending(dir_, kReadyEmptyDir);  // registered before it exists
      std::error_code ec;
      fs::create_directories(dir_, ec);
      if (ec) fail(dir_, "cannot create the output folder: " + ec.message());
    } else {
      fail(dir_, "cannot use the output folder: " + errno_text());
    }
    fd_ = ::open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd_ < 0) fail(dir_, "cannot open the output folder: " + errno_text());
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      if (errno != EWOULDBLOCK) fail(dir_, "cannot lock the output folder: " + errno_text());
      struct stat ds {};
      const long pid = ::fstat(fd_, &ds) == 0 ? flock_holder(ds) : 0;
      fail(dir_, fmt::format("is in use by another cleanpath run ({}): wait for it to end or choose another output folder",
                             pid > 0 ? fmt::format("pid {}", pid) : std::string("pid unknown")));
    }
    // What is in the way of the new set, refused now rather than after the work.
    const std::set<std::string> owned = read_manifest(dir_ / OutputSet::kManifest);
    for (std::string name : names) {
      const bool folder = !name.empty() && name.back() == '/';
      if (folder) name.pop_back();
      const fs::path p = dir_ / name;
      struct stat ls {};
      if (::lstat(p.c_str(), &ls) != 0) continue;
      if (folder) {
        if (S_ISDIR(ls.st_mode) || (S_ISREG(ls.st_mode) && owned.count(name))) continue;
        fail(p, fmt::format("is {} that cleanpath did not write, where the output folder {}/ goes: move it away or "
                            "choose another output folder", entry_kind(ls.st_mode), name));
      }
      if (!S_ISREG(ls.st_mode))
        fail(p, fmt::format("is {} where the output file {} goes: cleanpath does not replace it (move it away or "
                            "choose another output folder)", entry_kind(ls.st_mode), name));
      check_output_is_not_input(p, inputs);
    }
    for (const InputFile& in : inputs) note_input(in.path);
  } catch (...) {
    release();
    throw;
  }
}

void OutputFolder::release() noexcept {
  if (slot_ >= 0) ::rmdir(dir_.c_str());  // only when this run created it and leaves it empty
  release_pending(slot_);
  slot_ = -1;
  if (fd_ >= 0) ::close(fd_);  // (releases the lock)
  fd_ = -1;
}

OutputFolder::~OutputFolder() { release(); }

OutputSet::OutputSet(const fs::path& dir, bool keep_previous)
    : dir_(dir.empty() ? fs::path(".") : dir), keep_previous_(keep_previous) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (!fs::is_directory(dir_, ec)) fail(dir_, "cannot create the output folder" + (ec ? ": " + ec.message() : std::string()));
  // Staging folders of runs that were killed outright (SIGKILL, power loss): their process is gone.
  for (const auto& e : fs::directory_iterator(dir_, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(kStagePrefix, 0) != 0) continue;
    const long pid = std::strtol(name.c_str() + kStagePrefix.size(), nullptr, 10);
    if (pid > 0 && pid != ::getpid() && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH)
      fs::remove_all(e.path(), ec);
  }
  stage_ = dir_ / fmt::format("{}{}-{}", kStagePrefix, ::getpid(), g_counter.fetch_add(1));
  slot_ = claim_pending(stage_, kReadyDir);  // registered before it exists
  if (::mkdir(stage_.c_str(), 0755) != 0) {
    const std::string why = errno_text();
    release_pending(slot_);
    slot_ = -1;
    fail(dir_, "cannot create a staging folder for the outputs: " + why);
  }
}

OutputSet::~OutputSet() {
  std::error_code ec;
  fs::remove_all(stage_, ec);
  release_pending(slot_);
}

fs::path OutputSet::path(const fs::path& relative) {
  const std::string rel = clean_relative(relative);
  if (rel.empty()) fail(dir_ / relative, "not a file name an output set may hold");
  const fs::path p = stage_ / rel;
  std::error_code ec;
  fs::create_directories(p.parent_path(), ec);
  return p;
}

void OutputSet::write(const fs::path& relative, std::string_view contents) { write_file_atomic(path(relative), contents); }

void OutputSet::commit() {
  if (committed_) fail(dir_, "output set committed twice");
  // The new set: every file staged (relative paths, sorted), which the manifest lists.
  std::set<std::string> files, top;
  for (const auto& e : fs::recursive_directory_iterator(stage_)) {
    if (e.is_directory() && !e.is_symlink()) continue;
    const std::string rel = e.path().lexically_relative(stage_).generic_string();
    if (rel.find(".tmp-") != std::string::npos) fail(e.path(), "an output of the set is still being written");
    files.insert(rel);
    top.insert(rel.substr(0, rel.find('/')));
  }
  std::set<std::string> owned = read_manifest(dir_ / kManifest);
  // A file this run read (e.g. `plan OUT/scan.ply -o OUT`) is not ours to move or remove any more.
  for (auto it = owned.begin(); it != owned.end();) it = input_at(dir_ / *it) ? owned.erase(it) : std::next(it);
  std::set<std::string> listed = files;
  if (keep_previous_)  // the previous set's files stay, and stay listed (outside a folder this set replaces)
    for (const std::string& f : owned)
      if (!top.count(f.substr(0, f.find('/'))) && fs::exists(status_of(dir_ / f))) listed.insert(f);
  std::string manifest;
  for (const std::string& f : listed) manifest += f + "\n";
  write_file_atomic(stage_ / kManifest, manifest);
  std::set<std::string> old_top;
  for (const std::string& f : owned) old_top.insert(f.substr(0, f.find('/')));
  std::vector<std::string> top_dirs;  // (decided before the swap moves them)
  for (const std::string& t : top)
    if (fs::is_directory(status_of(stage_ / t))) top_dirs.push_back(t);
  Swap swap(dir_, stage_, owned);
  {
    const SwapSection section;
    try {
      // Old entries first (programs no longer produced vanish before the new plan appears), then
      // the new set, the manifest last.
      for (const std::string& t : old_top)
        if (!top.count(t) && !keep_previous_) swap.retire(t);
      for (const std::string& t : top_dirs) swap.place(t);
      for (const std::string& t : top)
        if (!std::count(top_dirs.begin(), top_dirs.end(), t)) swap.place(t);
      swap.place(kManifest);
    } catch (...) {
      swap.journal().undo();
      throw;
    }
    committed_ = true;
  }
  std::error_code ec;
  fs::remove_all(stage_, ec);  // the old set, exchanged or retired into it
}

}  // namespace cleanpath
