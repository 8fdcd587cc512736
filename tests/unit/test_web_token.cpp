// The web console's operator tokens (issue 19 §3, proto/web_token.hpp): a token made from the
// server key verifies until it expires; an altered, foreign, expired or malformed one is refused
// with the reason; the secret depends on the server key; --ttl bounds are enforced.
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "proto/curve_keys.hpp"
#include "proto/web_token.hpp"

namespace {

using namespace sai;

std::string secret_of_new_key() {
  auto kp = proto::generate_curve_keypair();
  EXPECT_TRUE(kp.has_value());
  auto s = proto::web_token_secret(kp->secret_key);
  EXPECT_TRUE(s.has_value());
  return *s;
}

TEST(WebToken, VerifiesUntilItExpires) {
  const auto secret = secret_of_new_key();
  auto t = proto::make_web_token(secret, 1000, 60.0);
  ASSERT_TRUE(t.has_value()) << t.error().message;
  EXPECT_EQ(t->expires_s, 1060);
  EXPECT_EQ(t->nonce.size(), 32u);
  auto v = proto::verify_web_token(secret, t->text, 1059);
  ASSERT_TRUE(v.has_value()) << v.error().message;
  EXPECT_EQ(v->nonce, t->nonce);
  EXPECT_EQ(v->expires_s, 1060);
  auto late = proto::verify_web_token(secret, t->text, 1060);
  ASSERT_FALSE(late.has_value());
  EXPECT_EQ(late.error().code, ErrorCode::kPermission);
  EXPECT_NE(late.error().message.find("expired 0 s ago"), std::string::npos)
      << late.error().message;
}

TEST(WebToken, TwoTokensHaveDifferentNonces) {
  const auto secret = secret_of_new_key();
  auto a = proto::make_web_token(secret, 1000, 60.0);
  auto b = proto::make_web_token(secret, 1000, 60.0);
  ASSERT_TRUE(a && b);
  EXPECT_NE(a->nonce, b->nonce);
  EXPECT_NE(a->text, b->text);
}

TEST(WebToken, AlteredTokensAreRefused) {
  const auto secret = secret_of_new_key();
  auto t = proto::make_web_token(secret, 1000, 60.0);
  ASSERT_TRUE(t.has_value());
  // A later expiry with the same MAC: the MAC covers the expiry.
  std::string longer = t->text;
  longer.replace(3, 4, "9999");
  auto v = proto::verify_web_token(secret, longer, 1000);
  ASSERT_FALSE(v.has_value());
  EXPECT_NE(v.error().message.find("wrong MAC"), std::string::npos) << v.error().message;
  // One flipped MAC digit.
  std::string flipped = t->text;
  flipped.back() = flipped.back() == '0' ? '1' : '0';
  EXPECT_FALSE(proto::verify_web_token(secret, flipped, 1000).has_value());
  // One flipped nonce digit.
  std::string nonce = t->text;
  const auto dot = nonce.find('.', 3);
  nonce[dot + 1] = nonce[dot + 1] == 'a' ? 'b' : 'a';
  EXPECT_FALSE(proto::verify_web_token(secret, nonce, 1000).has_value());
}

TEST(WebToken, ATokenOfAnotherServerKeyIsRefused) {
  auto t = proto::make_web_token(secret_of_new_key(), 1000, 60.0);
  ASSERT_TRUE(t.has_value());
  auto v = proto::verify_web_token(secret_of_new_key(), t->text, 1000);
  ASSERT_FALSE(v.has_value());
  EXPECT_EQ(v.error().code, ErrorCode::kPermission);
}

TEST(WebToken, MalformedTokensNameTheProblem) {
  const auto secret = secret_of_new_key();
  for (const std::string bad :
       {"", "v1", "v2.1060.00000000000000000000000000000000.", "v1.1060.abc.def",
        "v1.x.00000000000000000000000000000000."
        "0000000000000000000000000000000000000000000000000000000000000000",
        "v1.1060.00000000000000000000000000000000."
        "0000000000000000000000000000000000000000000000000000000000000000.extra"}) {
    auto v = proto::verify_web_token(secret, bad, 1000);
    ASSERT_FALSE(v.has_value()) << bad;
    EXPECT_EQ(v.error().code, ErrorCode::kParse) << bad << ": " << v.error().message;
  }
}

TEST(WebToken, SecretNeedsAServerKeyAndTtlIsBounded) {
  EXPECT_FALSE(proto::web_token_secret("short").has_value());
  const auto secret = secret_of_new_key();
  EXPECT_FALSE(proto::make_web_token(secret, 1000, 0.0).has_value());
  EXPECT_FALSE(proto::make_web_token(secret, 1000, -5.0).has_value());
  EXPECT_FALSE(
      proto::make_web_token(secret, 1000, std::numeric_limits<double>::infinity()).has_value());
  EXPECT_FALSE(proto::make_web_token(secret, 1000, proto::kWebTokenMaxTtlS + 1).has_value());
  EXPECT_TRUE(proto::make_web_token(secret, 1000, proto::kWebTokenMaxTtlS).has_value());
  EXPECT_FALSE(proto::make_web_token("not 32 bytes", 1000, 60.0).has_value());
}

}  // namespace
