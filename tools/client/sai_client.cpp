#include "tools/client/sai_client.hpp"

#include <cerrno>

#include <zmq.hpp>

#include "proto/curve_keys.hpp"
#include "proto/endpoint.hpp"
#include "shared/realtime/clock.hpp"

namespace sai::client {

struct Client::Impl {
  zmq::context_t ctx{1};
  zmq::socket_t dealer{ctx, zmq::socket_type::dealer};
  zmq::socket_t sub{ctx, zmq::socket_type::sub};
  bool has_sub = false;
};

Client::Client(std::unique_ptr<Impl> impl, ClientOptions options)
    : impl_(std::move(impl)), options_(std::move(options)) {}
Client::~Client() = default;

std::string describe(const v1::Error& e) {
  return v1::Error::Code_Name(e.code()) + ": " + e.message();
}

v1::Pose make_pose(double x, double y, double z, double qw, double qx, double qy, double qz) {
  v1::Pose p;
  p.mutable_position()->set_x(x);
  p.mutable_position()->set_y(y);
  p.mutable_position()->set_z(z);
  p.mutable_orientation()->set_w(qw);
  p.mutable_orientation()->set_x(qx);
  p.mutable_orientation()->set_y(qy);
  p.mutable_orientation()->set_z(qz);
  return p;
}

Result<std::unique_ptr<Client>> Client::connect(const ClientOptions& options) {
  auto eps = proto::operator_endpoints(options.endpoint);
  if (!eps) return std::unexpected(eps.error());
  auto impl = std::make_unique<Impl>();
  try {
    std::vector<zmq::socket_t*> socks{&impl->dealer};
    if (options.telemetry) socks.push_back(&impl->sub);
    if (!options.insecure) {
      if (options.server_key_file.empty() || options.key_file.empty()) {
        return make_error(ErrorCode::kInvalidArgument,
                          "authentication is on: give --server-key FILE (the server's .pub) and "
                          "--key FILE (your .key from `saictl keygen`), or --insecure against an "
                          "insecure sai-host");
      }
      auto server = proto::read_curve_key(options.server_key_file);
      if (!server) return std::unexpected(server.error());
      auto secret = proto::read_curve_secret_key(options.key_file);
      if (!secret) return std::unexpected(secret.error());
      auto pub = proto::curve_public_of(*secret);
      if (!pub) return std::unexpected(pub.error());
      for (auto* s : socks) {
        s->set(zmq::sockopt::curve_serverkey, *server);
        s->set(zmq::sockopt::curve_secretkey, *secret);
        s->set(zmq::sockopt::curve_publickey, *pub);
      }
    }
    for (auto* s : socks) s->set(zmq::sockopt::linger, 0);
    impl->dealer.set(zmq::sockopt::sndhwm, 100000);
    impl->dealer.set(zmq::sockopt::rcvhwm, 100000);
    impl->dealer.connect(eps->first);
    if (options.telemetry) {
      impl->sub.set(zmq::sockopt::subscribe, "");
      impl->sub.set(zmq::sockopt::rcvhwm, 100000);
      impl->sub.connect(eps->second);
      impl->has_sub = true;
    }
  } catch (const zmq::error_t& e) {
    return make_error(ErrorCode::kIo, "cannot connect to " + options.endpoint + ": " + e.what());
  }
  std::unique_ptr<Client> c(new Client(std::move(impl), options));
  v1::Frame hello;
  hello.mutable_hello()->set_client_name(options.name);
  hello.mutable_hello()->set_client_version("sai_client 0.1");
  hello.mutable_hello()->set_role(options.role);
  auto r = c->request(hello);
  if (!r) {
    return make_error(
        r.error().code,
        r.error().message + (options.insecure ? ""
                                              : " (with CURVE on, an unknown or wrong "
                                                "key looks like this: check that "
                                                "your .pub is in the server's "
                                                "clients/operators/ or "
                                                "clients/observers/ folder)"));
  }
  if (r->has_error()) return make_error(ErrorCode::kInvalidArgument, describe(r->error()));
  if (!r->has_welcome()) return make_error(ErrorCode::kParse, "hello: expected a Welcome reply");
  c->welcome_ = r->welcome();
  return c;
}

Result<void> Client::send_async(v1::Frame f) {
  proto::stamp(f, options_.name, next_seq());
  const std::string s = proto::encode(f);
  try {
    if (!impl_->dealer.send(zmq::buffer(s), zmq::send_flags::dontwait)) {
      return make_error(ErrorCode::kTimeout, "send queue full (sai-host not reading?)");
    }
  } catch (const zmq::error_t& e) {
    return make_error(ErrorCode::kIo, std::string("send failed: ") + e.what());
  }
  ++outstanding_;
  return {};
}

namespace {

// zmq::poll that reports a signal (EINTR, e.g. SIGINT during `saictl record`) as false instead
// of throwing, so the callers' stop flags are looked at.
bool wait_readable(zmq::pollitem_t* items, std::int64_t timeout_ms) {
  try {
    zmq::poll(items, 1, std::chrono::milliseconds(timeout_ms));
    return true;
  } catch (const zmq::error_t& e) {
    if (e.num() == EINTR) return false;
    throw;
  }
}

}  // namespace

Result<v1::Frame> Client::wait_reply(int timeout_ms) {
  zmq::pollitem_t items[] = {{static_cast<void*>(impl_->dealer), 0, ZMQ_POLLIN, 0}};
  const std::int64_t end = realtime::monotonic_ns() + std::int64_t{timeout_ms} * 1000000;
  while (true) {
    zmq::message_t m;
    if (impl_->dealer.recv(m, zmq::recv_flags::dontwait)) {
      if (outstanding_ > 0) --outstanding_;
      auto f = proto::decode(m.data(), m.size());
      if (!f)
        return make_error(ErrorCode::kParse, "bad reply from sai-host: " + f.error().message());
      return *f;
    }
    const std::int64_t left = (end - realtime::monotonic_ns()) / 1000000;
    if (left <= 0) {
      return make_error(ErrorCode::kTimeout, "no reply from sai-host at " + options_.endpoint +
                                                 " within " + std::to_string(timeout_ms) +
                                                 " ms; is it running (and is the key right)?");
    }
    if (!wait_readable(items, left)) {
      return make_error(ErrorCode::kIo, "interrupted while waiting for a reply from sai-host");
    }
  }
}

int Client::poll_replies(int timeout_ms) {
  int n = 0;
  const std::int64_t end = realtime::monotonic_ns() + std::int64_t{timeout_ms} * 1000000;
  while (outstanding_ > 0) {
    const std::int64_t left = std::max<std::int64_t>(0, (end - realtime::monotonic_ns()) / 1000000);
    auto r = wait_reply(static_cast<int>(left));
    if (!r) break;
    ++n;
    if (r->has_error()) {
      ++async_errors_;
      last_async_error_ = r->error();
    }
    if (left == 0) {
      // keep draining what is already there without waiting
      continue;
    }
  }
  return n;
}

Result<v1::Frame> Client::request(v1::Frame f) {
  if (outstanding_ > 0) poll_replies(options_.timeout_ms);
  auto s = send_async(std::move(f));
  if (!s) return std::unexpected(s.error());
  return wait_reply(options_.timeout_ms);
}

Result<v1::Frame> Client::request(v1::Frame f, int timeout_ms) {
  if (outstanding_ > 0) poll_replies(options_.timeout_ms);
  auto s = send_async(std::move(f));
  if (!s) return std::unexpected(s.error());
  return wait_reply(timeout_ms);
}

Result<v1::Frame> Client::request_raw(const std::string& bytes) {
  if (outstanding_ > 0) poll_replies(options_.timeout_ms);
  try {
    impl_->dealer.send(zmq::buffer(bytes), zmq::send_flags::none);
  } catch (const zmq::error_t& e) {
    return make_error(ErrorCode::kIo, std::string("send failed: ") + e.what());
  }
  ++outstanding_;
  return wait_reply(options_.timeout_ms);
}

Result<void> Client::simple(v1::Frame f) {
  const std::string what = proto::body_name(f);
  auto r = request(std::move(f));
  if (!r) return std::unexpected(r.error());
  if (r->has_error())
    return make_error(ErrorCode::kInvalidArgument, what + ": " + describe(r->error()));
  return {};
}

Result<void> Client::acquire_lease() {
  v1::Frame f;
  f.mutable_lease()->set_action(v1::LeaseRequest::ACQUIRE);
  auto r = request(f);
  if (!r) return std::unexpected(r.error());
  if (r->has_error()) return make_error(ErrorCode::kPermission, "lease: " + describe(r->error()));
  return {};
}

Result<void> Client::release_lease() {
  v1::Frame f;
  f.mutable_lease()->set_action(v1::LeaseRequest::RELEASE);
  auto r = request(f);
  if (!r) return std::unexpected(r.error());
  if (r->has_error()) return make_error(ErrorCode::kPermission, "lease: " + describe(r->error()));
  return {};
}

Result<v1::Status> Client::status() {
  v1::Frame f;
  f.mutable_status_request();
  auto r = request(f);
  if (!r) return std::unexpected(r.error());
  if (r->has_error()) return make_error(ErrorCode::kInvalidArgument, describe(r->error()));
  if (!r->has_status()) return make_error(ErrorCode::kParse, "status: expected a Status reply");
  return r->status();
}

std::optional<v1::Frame> Client::next_telemetry(int timeout_ms) {
  if (!impl_->has_sub) return std::nullopt;
  zmq::pollitem_t items[] = {{static_cast<void*>(impl_->sub), 0, ZMQ_POLLIN, 0}};
  const std::int64_t end = realtime::monotonic_ns() + std::int64_t{timeout_ms} * 1000000;
  while (true) {
    zmq::message_t m;
    if (impl_->sub.recv(m, zmq::recv_flags::dontwait)) {
      auto f = proto::decode(m.data(), m.size());
      if (f) return *f;
      continue;
    }
    const std::int64_t left = (end - realtime::monotonic_ns()) / 1000000;
    if (left <= 0) return std::nullopt;
    if (!wait_readable(items, left)) return std::nullopt;  // a signal: let the caller look
  }
}

std::optional<v1::RobotState> Client::latest_state(int timeout_ms) {
  std::optional<v1::RobotState> out;
  const std::int64_t end = realtime::monotonic_ns() + std::int64_t{timeout_ms} * 1000000;
  while (true) {
    const int left =
        static_cast<int>(std::max<std::int64_t>(0, (end - realtime::monotonic_ns()) / 1000000));
    auto f = next_telemetry(out ? 0 : left);
    if (!f) return out;
    if (f->has_robot_state()) out = f->robot_state();
  }
}

}  // namespace sai::client
