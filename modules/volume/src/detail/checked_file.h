#pragma once
// A file output stream buffer that keeps the system's reason for a failed write (the .vdb and
// .vti writers: OpenVDB and VTK look at their streams' state too little, or report errno
// values picked up after the fact).
#include <cerrno>
#include <fcntl.h>
#include <ios>
#include <streambuf>
#include <string>
#include <unistd.h>

namespace cubist::volume::detail {

/// An output stream buffer on a file descriptor, seekable (OpenVDB seeks back to write grid
/// offsets), that remembers the errno of the first failed system call.
class CheckedFileBuf : public std::streambuf {
public:
    explicit CheckedFileBuf(const std::string& path)
    {
        mFd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
        if (mFd < 0) mErrno = errno;
        setp(mBuf, mBuf + sizeof mBuf);
    }
    ~CheckedFileBuf() override
    {
        if (mFd >= 0) ::close(mFd);
    }
    CheckedFileBuf(const CheckedFileBuf&) = delete;
    CheckedFileBuf& operator=(const CheckedFileBuf&) = delete;

    /// Flushes and closes; returns 0 or the errno of the first failure (open, write, seek, close).
    int finish()
    {
        flushBuffer();
        if (mFd >= 0) {
            if (::close(mFd) != 0 && mErrno == 0) mErrno = errno;
            mFd = -1;
        }
        return mErrno;
    }

protected:
    int_type overflow(int_type c) override
    {
        if (!flushBuffer()) return traits_type::eof();
        if (!traits_type::eq_int_type(c, traits_type::eof())) {
            *pptr() = traits_type::to_char_type(c);
            pbump(1);
        }
        return traits_type::not_eof(c);
    }
    std::streamsize xsputn(const char* s, std::streamsize n) override
    {
        if (n < std::streamsize(epptr() - pptr())) return std::streambuf::xsputn(s, n);
        if (!flushBuffer() || !writeAll(s, std::size_t(n))) return 0;
        return n;
    }
    int sync() override { return flushBuffer() ? 0 : -1; }
    pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode) override
    {
        if (!flushBuffer()) return pos_type(off_type(-1));
        const int whence = dir == std::ios_base::beg ? SEEK_SET : dir == std::ios_base::cur ? SEEK_CUR : SEEK_END;
        const off_t r = ::lseek(mFd, off_t(off), whence);
        if (r < 0) {
            fail(errno);
            return pos_type(off_type(-1));
        }
        return pos_type(off_type(r));
    }
    pos_type seekpos(pos_type p, std::ios_base::openmode m) override
    {
        return seekoff(off_type(p), std::ios_base::beg, m);
    }

private:
    void fail(int e)
    {
        if (mErrno == 0) mErrno = e ? e : EIO;
    }
    bool writeAll(const char* p, std::size_t n)
    {
        if (mFd < 0 || mErrno != 0) return false;
        while (n > 0) {
            const ssize_t k = ::write(mFd, p, n);
            if (k < 0 && errno == EINTR) continue;
            if (k <= 0) {
                fail(k < 0 ? errno : EIO);
                return false;
            }
            p += k;
            n -= std::size_t(k);
        }
        return true;
    }
    bool flushBuffer()
    {
        const std::size_t n = std::size_t(pptr() - pbase());
        setp(mBuf, mBuf + sizeof mBuf);
        return n == 0 ? mErrno == 0 && mFd >= 0 : writeAll(mBuf, n);
    }

    int mFd = -1;
    int mErrno = 0;
    char mBuf[1 << 16];
};

} // namespace cubist::volume::detail
