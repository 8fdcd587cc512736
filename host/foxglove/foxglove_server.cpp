#include "host/foxglove/foxglove_server.hpp"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <pthread.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/core/detail/base64.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "foxglove/FrameTransforms.pb.h"
#include "foxglove/SceneUpdate.pb.h"
#include "shared/realtime/clock.hpp"

namespace sai::host::foxglove {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using nlohmann::json;

namespace {

constexpr const char* kSubprotocol = "foxglove.websocket.v1";

void add_file(const google::protobuf::FileDescriptor* f, std::set<std::string>& seen,
              google::protobuf::FileDescriptorSet& set) {
  if (!seen.insert(f->name()).second) return;
  for (int i = 0; i < f->dependency_count(); ++i) add_file(f->dependency(i), seen, set);
  f->CopyTo(set.add_file());
}

std::string schema_b64(const google::protobuf::Descriptor* d) {
  google::protobuf::FileDescriptorSet set;
  std::set<std::string> seen;
  add_file(d->file(), seen, set);
  const std::string bin = set.SerializeAsString();
  std::string out(beast::detail::base64::encoded_size(bin.size()), '\0');
  out.resize(beast::detail::base64::encode(out.data(), bin.data(), bin.size()));
  return out;
}

void set_stamp(google::protobuf::Timestamp* t, std::int64_t ns) {
  t->set_seconds(ns / 1'000'000'000);
  t->set_nanos(static_cast<std::int32_t>(ns % 1'000'000'000));
}

void set_pose(::foxglove::Pose* p, const Eigen::Vector3d& t, const Eigen::Quaterniond& q) {
  p->mutable_position()->set_x(t.x());
  p->mutable_position()->set_y(t.y());
  p->mutable_position()->set_z(t.z());
  p->mutable_orientation()->set_x(q.x());
  p->mutable_orientation()->set_y(q.y());
  p->mutable_orientation()->set_z(q.z());
  p->mutable_orientation()->set_w(q.w());
}

void set_color(::foxglove::Color* c, double r, double g, double b, double a) {
  c->set_r(r);
  c->set_g(g);
  c->set_b(b);
  c->set_a(a);
}

// A capsule p0-p1 of radius r: a cylinder along the segment plus a sphere at each end.
void add_capsule(::foxglove::SceneEntity* e, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                 double r, double cr, double cg, double cb, double ca) {
  const Eigen::Vector3d d = p1 - p0;
  const double len = d.norm();
  if (len > 1e-9) {
    auto* cyl = e->add_cylinders();
    const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d / len);
    set_pose(cyl->mutable_pose(), 0.5 * (p0 + p1), q);
    cyl->mutable_size()->set_x(2 * r);
    cyl->mutable_size()->set_y(2 * r);
    cyl->mutable_size()->set_z(len);
    cyl->set_bottom_scale(1.0);
    cyl->set_top_scale(1.0);
    set_color(cyl->mutable_color(), cr, cg, cb, ca);
  }
  for (const auto* p : {&p0, &p1}) {
    auto* s = e->add_spheres();
    set_pose(s->mutable_pose(), *p, Eigen::Quaterniond::Identity());
    s->mutable_size()->set_x(2 * r);
    s->mutable_size()->set_y(2 * r);
    s->mutable_size()->set_z(2 * r);
    set_color(s->mutable_color(), cr, cg, cb, ca);
  }
}

struct Channel {
  std::uint32_t id = 0;
  std::string topic, schema_name, schema;
};

struct Session;

}  // namespace

struct FoxgloveServer::Impl {
  FoxgloveOptions options;
  robot::RobotModel model;
  net::io_context io{1};
  tcp::acceptor acceptor{io};
  net::steady_timer timer{io};
  std::thread thread;
  std::set<std::shared_ptr<Session>> sessions;
  std::vector<Channel> channels;
  std::map<std::string, std::uint32_t> channel_of;  // topic -> id
  std::string server_info, advertise;
  std::mutex mu;
  struct Item {
    v1::Frame frame;
    std::int64_t log_ns = 0;
  };
  std::deque<Item> queue;
  std::atomic<std::uint64_t> clients{0}, sent{0}, dropped_ingest{0}, dropped_client{0};
  std::map<std::string, v1::ObstacleSet> obstacles;  // by arm ("" = every arm)
  std::int64_t last_scene_ns = 0;
  std::vector<kinematics::ChainState> fk;
  std::uint32_t session_counter = 0;

  void accept();
  void tick();
  void broadcast(const std::string& topic, std::int64_t log_ns, const std::string& payload);
  void on_robot_state(const v1::RobotState& rs, std::int64_t log_ns);
};

namespace {

struct Session : std::enable_shared_from_this<Session> {
  FoxgloveServer::Impl& im;
  websocket::stream<beast::tcp_stream> ws;
  beast::flat_buffer buf;
  http::request<http::string_body> req;
  std::deque<std::pair<bool, std::string>> out;  // (text, bytes)
  bool writing = false;
  bool closed = false;
  std::map<std::uint32_t, std::uint32_t> subs;  // subscription id -> channel id

  Session(FoxgloveServer::Impl& i, tcp::socket s) : im(i), ws(std::move(s)) {}

  void start() {
    auto self = shared_from_this();
    http::async_read(ws.next_layer(), buf, req, [self](beast::error_code ec, std::size_t) {
      if (ec) return;
      self->on_http();
    });
  }
  void on_http() {
    const auto offered = std::string(req[http::field::sec_websocket_protocol]);
    if (!websocket::is_upgrade(req) || offered.find(kSubprotocol) == std::string::npos) {
      beast::error_code ec;
      ws.next_layer().socket().close(ec);  // not a Foxglove WebSocket client
      return;
    }
    ws.set_option(websocket::stream_base::decorator([](websocket::response_type& res) {
      res.set(http::field::sec_websocket_protocol, kSubprotocol);
      res.set(http::field::server, "sai-host");
    }));
    ws.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    auto self = shared_from_this();
    ws.async_accept(req, [self](beast::error_code ec) {
      if (ec) return;
      self->im.sessions.insert(self);
      self->im.clients.store(self->im.sessions.size());
      self->send(true, self->im.server_info);
      self->send(true, self->im.advertise);
      self->read();
    });
  }
  void close() {
    if (closed) return;
    closed = true;
    im.sessions.erase(shared_from_this());
    im.clients.store(im.sessions.size());
    beast::error_code ec;
    ws.next_layer().socket().close(ec);
  }
  void read() {
    auto self = shared_from_this();
    ws.async_read(buf, [self](beast::error_code ec, std::size_t) {
      if (ec) {
        self->close();
        return;
      }
      if (self->ws.got_text()) self->handle(beast::buffers_to_string(self->buf.data()));
      self->buf.consume(self->buf.size());
      self->read();
    });
  }
  void status(int level, const std::string& msg) {
    send(true, json{{"op", "status"}, {"level", level}, {"message", msg}}.dump());
  }
  void handle(const std::string& text) {
    const json j = json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("op") || !j["op"].is_string()) {
      status(2, "not a JSON object with an \"op\"");
      return;
    }
    const std::string op = j["op"];
    if (op == "subscribe" && j.contains("subscriptions") && j["subscriptions"].is_array()) {
      for (const auto& s : j["subscriptions"]) {
        if (!s.is_object() || !s.contains("id") || !s.contains("channelId") ||
            !s["id"].is_number_unsigned() || !s["channelId"].is_number_unsigned()) {
          status(2, "subscribe: each subscription needs unsigned id and channelId");
          continue;
        }
        const auto id = s["id"].get<std::uint32_t>();
        const auto ch = s["channelId"].get<std::uint32_t>();
        if (ch == 0 || ch > im.channels.size()) {
          status(2, "subscribe: unknown channelId " + std::to_string(ch));
        } else if (subs.contains(id)) {
          status(2, "subscribe: subscription id " + std::to_string(id) + " is in use");
        } else {
          subs[id] = ch;
        }
      }
    } else if (op == "unsubscribe" && j.contains("subscriptionIds") && j["subscriptionIds"].is_array()) {
      for (const auto& id : j["subscriptionIds"]) {
        if (id.is_number_unsigned()) subs.erase(id.get<std::uint32_t>());
      }
    } else {
      status(1, "op '" + op + "' is not supported by sai-host (subscribe, unsubscribe)");
    }
  }
  void send(bool text, std::string bytes) {
    if (closed) return;
    if (out.size() >= im.options.client_queue) {
      im.dropped_client.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    out.emplace_back(text, std::move(bytes));
    if (!writing) write_next();
  }
  void write_next() {
    writing = true;
    ws.text(out.front().first);
    auto self = shared_from_this();
    ws.async_write(net::buffer(out.front().second), [self](beast::error_code ec, std::size_t) {
      if (ec) {
        self->close();
        return;
      }
      if (!self->out.front().first) self->im.sent.fetch_add(1, std::memory_order_relaxed);
      self->out.pop_front();
      if (self->out.empty()) self->writing = false;
      else self->write_next();
    });
  }
};

}  // namespace

void FoxgloveServer::Impl::accept() {
  acceptor.async_accept([this](beast::error_code ec, tcp::socket s) {
    if (ec) return;  // closed
    std::make_shared<Session>(*this, std::move(s))->start();
    accept();
  });
}

void FoxgloveServer::Impl::broadcast(const std::string& topic, std::int64_t log_ns,
                                     const std::string& payload) {
  const auto it = channel_of.find(topic);
  if (it == channel_of.end()) return;
  for (const auto& s : std::vector<std::shared_ptr<Session>>(sessions.begin(), sessions.end())) {
    for (const auto& [sub, ch] : s->subs) {
      if (ch != it->second) continue;
      std::string m;
      m.reserve(13 + payload.size());
      m.push_back('\x01');
      for (int i = 0; i < 4; ++i) m.push_back(static_cast<char>((sub >> (8 * i)) & 0xFF));
      const auto t = static_cast<std::uint64_t>(log_ns);
      for (int i = 0; i < 8; ++i) m.push_back(static_cast<char>((t >> (8 * i)) & 0xFF));
      m += payload;
      s->send(false, std::move(m));
    }
  }
}

void FoxgloveServer::Impl::on_robot_state(const v1::RobotState& rs, std::int64_t log_ns) {
  ::foxglove::FrameTransforms tf;
  ::foxglove::SceneUpdate scene;
  scene.add_deletions()->set_type(::foxglove::SceneEntityDeletion::ALL);
  set_stamp(scene.mutable_deletions(0)->mutable_timestamp(), log_ns);
  auto add_tf = [&](const std::string& parent, const std::string& child, const Eigen::Isometry3d& T) {
    auto* t = tf.add_transforms();
    set_stamp(t->mutable_timestamp(), log_ns);
    t->set_parent_frame_id(parent);
    t->set_child_frame_id(child);
    const Eigen::Quaterniond q(T.rotation());
    t->mutable_translation()->set_x(T.translation().x());
    t->mutable_translation()->set_y(T.translation().y());
    t->mutable_translation()->set_z(T.translation().z());
    t->mutable_rotation()->set_x(q.x());
    t->mutable_rotation()->set_y(q.y());
    t->mutable_rotation()->set_z(q.z());
    t->mutable_rotation()->set_w(q.w());
  };
  for (const auto& a : rs.arms()) {
    const int idx = model.arm_index(a.arm());
    if (idx < 0) continue;
    const auto& arm = model.arms[static_cast<std::size_t>(idx)];
    const int dof = arm.chain.dof();
    if (a.position_size() != dof) continue;
    auto& st = fk[static_cast<std::size_t>(idx)];
    arm.chain.forward(std::span<const double>(a.position().data(), static_cast<std::size_t>(dof)), st);
    add_tf("world", a.arm() + "/link0", st.link[0]);
    for (int i = 1; i <= dof; ++i) {
      add_tf(a.arm() + "/link" + std::to_string(i - 1), a.arm() + "/link" + std::to_string(i),
             st.link[static_cast<std::size_t>(i - 1)].inverse() * st.link[static_cast<std::size_t>(i)]);
    }
    add_tf(a.arm() + "/link" + std::to_string(dof), a.arm() + "/ee",
           st.link[static_cast<std::size_t>(dof)].inverse() * st.ee);
    auto* e = scene.add_entities();
    set_stamp(e->mutable_timestamp(), log_ns);
    e->set_frame_id("world");
    e->set_id(a.arm() + "/capsules");
    for (const auto& c : arm.capsules) {
      const auto& T = st.link[static_cast<std::size_t>(c.link)];
      add_capsule(e, T * c.p0, T * c.p1, c.radius, 0.2, 0.5, 0.9, 0.5);
    }
  }
  for (const auto& [arm, set] : obstacles) {
    for (const auto& o : set.obstacles()) {
      auto* e = scene.add_entities();
      set_stamp(e->mutable_timestamp(), log_ns);
      e->set_frame_id("world");
      e->set_id("obstacle/" + (arm.empty() ? std::string() : arm + "/") + std::to_string(o.id()));
      const auto& p = o.pose().position();
      const auto& q = o.pose().orientation();
      const Eigen::Vector3d c(p.x(), p.y(), p.z());
      Eigen::Quaterniond rq(q.w(), q.x(), q.y(), q.z());
      if (rq.norm() < 1e-9) rq = Eigen::Quaterniond::Identity();
      rq.normalize();
      const auto& s = o.size();
      if (o.shape() == v1::Obstacle::SPHERE) {
        auto* sp = e->add_spheres();
        set_pose(sp->mutable_pose(), c, rq);
        sp->mutable_size()->set_x(2 * s.x());
        sp->mutable_size()->set_y(2 * s.x());
        sp->mutable_size()->set_z(2 * s.x());
        set_color(sp->mutable_color(), 0.9, 0.3, 0.2, 0.6);
      } else if (o.shape() == v1::Obstacle::BOX) {
        auto* b = e->add_cubes();
        set_pose(b->mutable_pose(), c, rq);
        b->mutable_size()->set_x(s.x());
        b->mutable_size()->set_y(s.y());
        b->mutable_size()->set_z(s.z());
        set_color(b->mutable_color(), 0.9, 0.3, 0.2, 0.6);
      } else {
        // Capsule / cylinder {r, length} along the obstacle's z axis.
        const Eigen::Vector3d half = rq * Eigen::Vector3d(0, 0, 0.5 * s.y());
        if (o.shape() == v1::Obstacle::CAPSULE) {
          add_capsule(e, c - half, c + half, s.x(), 0.9, 0.3, 0.2, 0.6);
        } else {
          auto* cy = e->add_cylinders();
          set_pose(cy->mutable_pose(), c, rq);
          cy->mutable_size()->set_x(2 * s.x());
          cy->mutable_size()->set_y(2 * s.x());
          cy->mutable_size()->set_z(s.y());
          cy->set_bottom_scale(1.0);
          cy->set_top_scale(1.0);
          set_color(cy->mutable_color(), 0.9, 0.3, 0.2, 0.6);
        }
      }
    }
  }
  broadcast("/tf", log_ns, tf.SerializeAsString());
  broadcast("/sai/scene", log_ns, scene.SerializeAsString());
}

void FoxgloveServer::Impl::tick() {
  std::deque<Item> batch;
  {
    std::lock_guard lk(mu);
    batch.swap(queue);
  }
  const auto period = static_cast<std::int64_t>(1e9 / std::max(0.1, options.scene_rate_hz));
  for (const auto& it : batch) {
    const auto& f = it.frame;
    if (f.has_obstacles()) {
      obstacles[f.obstacles().arm()] = f.obstacles();
      if (f.obstacles().arm().empty()) {
        for (auto o = obstacles.begin(); o != obstacles.end();) {
          o = o->first.empty() ? std::next(o) : obstacles.erase(o);
        }
      }
      last_scene_ns = 0;  // show it with the next state
      continue;
    }
    const auto* field = v1::Frame::descriptor()->FindFieldByNumber(static_cast<int>(f.body_case()));
    if (field == nullptr || field->message_type() == nullptr) continue;
    if (!sessions.empty()) {
      broadcast("/sai/" + field->name(), it.log_ns,
                f.GetReflection()->GetMessage(f, field).SerializeAsString());
    }
    if (f.has_robot_state() && !sessions.empty() && it.log_ns - last_scene_ns >= period) {
      last_scene_ns = it.log_ns;
      on_robot_state(f.robot_state(), it.log_ns);
    }
  }
  timer.expires_after(std::chrono::milliseconds(5));
  timer.async_wait([this](beast::error_code ec) {
    if (!ec) tick();
  });
}

FoxgloveServer::FoxgloveServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Result<std::unique_ptr<FoxgloveServer>> FoxgloveServer::start(const FoxgloveOptions& options,
                                                              const robot::RobotModel& model) {
  auto im = std::make_unique<Impl>();
  im->options = options;
  im->model = model;
  im->fk.resize(model.arms.size());
  const std::vector<std::pair<std::string, const google::protobuf::Descriptor*>> chans{
      {"/sai/robot_state", v1::RobotState::descriptor()},
      {"/sai/timing", v1::TimingStats::descriptor()},
      {"/sai/skill_status", v1::SkillStatus::descriptor()},
      {"/tf", ::foxglove::FrameTransforms::descriptor()},
      {"/sai/scene", ::foxglove::SceneUpdate::descriptor()}};
  json adv{{"op", "advertise"}, {"channels", json::array()}};
  for (const auto& [topic, d] : chans) {
    Channel c;
    c.id = static_cast<std::uint32_t>(im->channels.size() + 1);
    c.topic = topic;
    c.schema_name = d->full_name();
    c.schema = schema_b64(d);
    adv["channels"].push_back({{"id", c.id},
                               {"topic", c.topic},
                               {"encoding", "protobuf"},
                               {"schemaName", c.schema_name},
                               {"schema", c.schema},
                               {"schemaEncoding", "protobuf"}});
    im->channel_of[topic] = c.id;
    im->channels.push_back(std::move(c));
  }
  im->advertise = adv.dump();
  im->server_info = json{{"op", "serverInfo"},
                         {"name", "sai-host (" + model.name + ")"},
                         {"capabilities", json::array()},
                         {"supportedEncodings", json::array()},
                         {"metadata", {{"robot", model.name}}},
                         {"sessionId", std::to_string(realtime::monotonic_ns())}}
                       .dump();
  beast::error_code ec;
  const auto addr = net::ip::make_address(options.address, ec);
  if (ec) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--foxglove-address '" + options.address + "' is not an IP address");
  }
  const tcp::endpoint ep(addr, options.port);
  im->acceptor.open(ep.protocol(), ec);
  if (!ec) im->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) im->acceptor.bind(ep, ec);
  if (!ec) im->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) {
    return make_error(ErrorCode::kIo, "Foxglove WebSocket server: cannot listen on " +
                                          options.address + ":" + std::to_string(options.port) +
                                          " (" + ec.message() + "); choose another --foxglove-port");
  }
  auto* p = im.get();
  p->accept();
  p->tick();
  p->thread = std::thread([p] {
    pthread_setname_np(pthread_self(), "sai-foxglove");
    p->io.run();
  });
  return std::unique_ptr<FoxgloveServer>(new FoxgloveServer(std::move(im)));
}

FoxgloveServer::~FoxgloveServer() {
  auto* p = impl_.get();
  net::post(p->io, [p] {
    beast::error_code ec;
    p->acceptor.close(ec);
    p->timer.cancel();
    for (const auto& s : std::vector<std::shared_ptr<Session>>(p->sessions.begin(), p->sessions.end())) {
      s->close();
    }
    p->io.stop();
  });
  if (p->thread.joinable()) p->thread.join();
}

std::uint16_t FoxgloveServer::port() const { return impl_->acceptor.local_endpoint().port(); }

void FoxgloveServer::publish(const v1::Frame& f, std::int64_t log_time_ns) {
  auto& im = *impl_;
  std::lock_guard lk(im.mu);
  if (im.queue.size() >= im.options.queue_capacity) {
    im.dropped_ingest.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  im.queue.push_back({f, log_time_ns});
}

FoxgloveStats FoxgloveServer::stats() const {
  const auto& im = *impl_;
  return {im.clients.load(), im.sent.load(), im.dropped_ingest.load(), im.dropped_client.load()};
}

}  // namespace sai::host::foxglove
