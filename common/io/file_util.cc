#include "common/io/file_util.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <cerrno>
#include <algorithm>
#include <cstring>
#include <iterator>
#include <fstream>

namespace hair {
namespace {

Status ErrnoStatus(const std::string& what, const fs::path& path, int err) {
  std::string msg = what + " " + path.string() + ": " + std::strerror(err);
  if (err == ENOSPC) msg += " (the disk is full; free space and retry, nothing was renamed into place)";
  return IoError(msg);
}

}  // namespace

Result<std::vector<uint8_t>> ReadFileBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("cannot open " + path.string() + ": " + std::strerror(errno));
  std::vector<uint8_t> data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return IoError("read error on " + path.string());
  return data;
}

Result<std::string> ReadFileText(const fs::path& path) {
  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, ReadFileBytes(path));
  return std::string(bytes.begin(), bytes.end());
}

Status WriteFileSynced(const fs::path& path, std::span<const uint8_t> bytes) {
  int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return ErrnoStatus("cannot create", path, errno);
  size_t done = 0;
  while (done < bytes.size()) {
    ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      int err = errno;
      ::close(fd);
      return ErrnoStatus("cannot write", path, err);
    }
    done += size_t(n);
  }
  if (::fsync(fd) != 0) {
    int err = errno;
    ::close(fd);
    return ErrnoStatus("cannot fsync", path, err);
  }
  if (::close(fd) != 0) return ErrnoStatus("cannot close", path, errno);
  return Status::Ok();
}

Status WriteFileSynced(const fs::path& path, const std::string& text) {
  return WriteFileSynced(path, std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text.data()), text.size()));
}

Status SyncDirectory(const fs::path& dir) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return ErrnoStatus("cannot open folder", dir, errno);
  int rc = ::fsync(fd);
  int err = errno;
  ::close(fd);
  if (rc != 0) return ErrnoStatus("cannot fsync folder", dir, err);
  return Status::Ok();
}

Status WriteFileAtomic(const fs::path& path, std::span<const uint8_t> bytes) {
  fs::path tmp = path;
  tmp += ".tmp";
  Status s = WriteFileSynced(tmp, bytes);
  if (!s.ok()) {
    std::error_code ec;
    fs::remove(tmp, ec);
    return s;
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return IoError("cannot rename " + tmp.string() + " to " + path.string() + ": " + ec.message());
  return SyncDirectory(path.parent_path().empty() ? fs::path(".") : path.parent_path());
}

Status WriteFileAtomic(const fs::path& path, const std::string& text) {
  return WriteFileAtomic(path, std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text.data()), text.size()));
}

std::string Sha256Hex(std::span<const uint8_t> bytes) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_Digest(bytes.data(), bytes.size(), md, &len, EVP_sha256(), nullptr);
  static const char* kHex = "0123456789abcdef";
  std::string out;
  out.reserve(len * 2);
  for (unsigned i = 0; i < len; ++i) {
    out.push_back(kHex[md[i] >> 4]);
    out.push_back(kHex[md[i] & 15]);
  }
  return out;
}

Result<std::string> Sha256File(const fs::path& path) {
  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> bytes, ReadFileBytes(path));
  return Sha256Hex(bytes);
}

Result<fs::path> PathInside(const fs::path& root, const std::string& relative, const std::string& what) {
  const std::string outside = what + " '" + relative + "' is outside " + root.string();
  if (relative.empty()) return InvalidArgument(what + " '': expected a name inside " + root.string());
  if (fs::path(relative).is_absolute()) return InvalidArgument(outside + ": give a name inside it, not an absolute path");
  std::error_code ec_root, ec;
  const fs::path real_root = fs::weakly_canonical(root, ec_root);
  const fs::path real = fs::weakly_canonical(root / relative, ec);
  if (ec_root || ec) return InvalidArgument(outside + ": " + (ec_root ? ec_root : ec).message());
  auto [r, p] = std::mismatch(real_root.begin(), real_root.end(), real.begin(), real.end());
  // A trailing separator makes an empty last element of the root.
  if (r != real_root.end() && !(r->empty() && std::next(r) == real_root.end()))
    return InvalidArgument(outside + " (it resolves to " + real.string() + ")");
  if (p == real.end()) return InvalidArgument(outside + ": it names the folder itself");
  return root / relative;
}

}  // namespace hair
