#include "host/net/beast_listener.hpp"

#include <pthread.h>

#include <utility>

namespace sai::host::net {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;

BeastListener::~BeastListener() { stop(); }

Result<void> BeastListener::listen(const std::string& address, std::uint16_t port,
                                   const std::string& what, const std::string& flag) {
  boost::system::error_code ec;
  const auto addr = asio::ip::make_address(address, ec);
  if (ec) {
    return make_error(ErrorCode::kInvalidArgument,
                      flag + "-address '" + address + "' is not an IP address");
  }
  const tcp::endpoint ep(addr, port);
  acceptor_.open(ep.protocol(), ec);
  if (!ec) acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) acceptor_.bind(ep, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    return make_error(ErrorCode::kIo, what + ": cannot listen on " + address + ":" +
                                          std::to_string(port) + " (" + ec.message() +
                                          "); choose another " + flag + "-port");
  }
  port_ = acceptor_.local_endpoint(ec).port();
  return {};
}

void BeastListener::accept(std::function<void(tcp::socket)> on_connection) {
  on_connection_ = std::move(on_connection);
  accept_next();
}

void BeastListener::accept_next() {
  acceptor_.async_accept([this](boost::system::error_code ec, tcp::socket s) {
    if (ec) return;  // closed
    on_connection_(std::move(s));
    accept_next();
  });
}

void BeastListener::start(const char* thread_name) {
  thread_ = std::thread([this, thread_name] {
    pthread_setname_np(pthread_self(), thread_name);
    io_.run();
  });
}

void BeastListener::stop(const std::function<void()>& close_sessions) {
  if (!thread_.joinable()) return;
  asio::post(io_, [this, close_sessions] {
    boost::system::error_code ec;
    acceptor_.close(ec);
    if (close_sessions) close_sessions();
    io_.stop();
  });
  thread_.join();
}

}  // namespace sai::host::net
