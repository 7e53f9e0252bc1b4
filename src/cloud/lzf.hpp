#pragma once
// LZF, the byte-oriented LZ77 variant used by PCD "binary_compressed" (written here from the format
// description; no liblzf code). A stream is a sequence of items, each starting with a control byte c:
//   c < 32          literal run: the next c + 1 bytes are copied to the output as they are;
//   c >= 32         back-reference: length field L = c >> 5 (if L == 7, L += next byte),
//                   distance D = ((c & 31) << 8 | next byte) + 1; copy L + 2 bytes starting D bytes
//                   back in the output (the copy may overlap what it writes: D < L + 2 repeats).
// So matches are 3..264 bytes long and reach back 1..8192 bytes; the stream carries no length or
// checksum (the PCD header stores both sizes).
//
// compress() is deterministic. compress_chunks() compresses fixed 1 MiB chunks independently (in
// parallel); their concatenation is still one valid LZF stream (no reference crosses a chunk
// start), byte-identical for any thread count. On data without matches the compressor hashes
// fewer positions the longer it finds nothing (it still finds every run after a miss streak ends
// with a match; only compression of mixed data is slightly worse), which keeps incompressible
// blocks fast. decompress() is strict: it never reads or writes outside the
// given spans and reports the first bad item instead.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace cleanpath::lzf {

/// Largest output compress() can produce for `n` input bytes (one control byte per 32 literals).
constexpr std::size_t compress_bound(std::size_t n) { return n + n / 32 + 1; }

/// Largest output a valid stream of `n` compressed bytes can decode to: each 3-byte back-reference
/// yields at most 264 bytes (88 per input byte).
constexpr std::size_t max_expansion = 88;

/// Compresses `in` into `out`; `out.size()` must be at least compress_bound(in.size()). Returns the
/// number of bytes written.
std::size_t compress(std::span<const std::uint8_t> in, std::span<std::uint8_t> out);

/// Scratch bytes compress_chunks() needs for `n` input bytes.
std::size_t chunks_bound(std::size_t n);
/// Fixed-chunk parallel compression (chunk = 1 MiB) into `scratch` (at least chunks_bound(n)
/// bytes), same bytes for any thread count. Returns the compressed parts (views into scratch), in
/// order; concatenated they are one LZF stream.
std::vector<std::span<const std::uint8_t>> compress_chunks(std::span<const std::uint8_t> in,
                                                           std::span<std::uint8_t> scratch);
/// compress_chunks() concatenated.
std::vector<std::uint8_t> compress_chunked(std::span<const std::uint8_t> in);

struct DecodeResult {
  bool ok = false;
  std::size_t written = 0;     ///< output bytes produced (up to the error when !ok)
  std::size_t error_at = 0;    ///< input offset of the control byte of the bad item (when !ok)
  const char* what = "";       ///< what is wrong (when !ok)
};

/// Decompresses all of `in` into `out`. Fails (ok = false) on a truncated item, a back-reference
/// before the start of the output, or output that would exceed `out.size()`. The caller checks
/// `written` against the size it expects.
DecodeResult decompress(std::span<const std::uint8_t> in, std::span<std::uint8_t> out);

}  // namespace cleanpath::lzf
