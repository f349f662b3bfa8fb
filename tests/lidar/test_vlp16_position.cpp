// The VLP-16 position packet parser on packets built here from the manual's layout (a test-side
// encoder, independent of the parser): every PPS status, RMC and GGA in all four hemispheres,
// checksum failures, truncation and every other malformed field named in the error.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "core/base/alloc_guard.hpp"
#include "drivers/lidar/vlp16_position.hpp"
#include "tests/lidar/vlp16_position_builder.hpp"

namespace sylva::lidar {
namespace {

using Bytes = std::vector<std::byte>;
using test::position_packet;
using test::with_checksum;

Bytes rmc_packet(const std::string& body, std::uint8_t pps = 2, std::uint32_t ts = 2'442'968'444) {
  return position_packet(ts, pps, with_checksum(body) + "\r\n");
}

std::string error_of(const Bytes& b) {
  auto p = parse_vlp16_position(b);
  EXPECT_FALSE(p) << "parsed: " << std::string(p ? p->sentence() : "");
  return p ? std::string() : p.error().message;
}

TEST(Vlp16Position, ParsesTheManualsExamplePacket) {
  // The manual's example sentence (timestamp 0x919CBD7C = 2442968444 us past the hour).
  const std::string body = "GPRMC,214042,A,3708.3087,N,12139.5146,W,000.0,000.0,160311,014.8,E,A";
  auto p = parse_vlp16_position(rmc_packet(body));
  ASSERT_TRUE(p) << p.error().describe();
  EXPECT_EQ(p->timestamp_us, 2'442'968'444u);
  EXPECT_EQ(p->pps, PpsStatus::kLocked);
  EXPECT_EQ(p->sentence(), with_checksum(body));
  const NmeaFix& f = p->nmea;
  EXPECT_EQ(f.sentence, NmeaSentence::kRmc);
  EXPECT_EQ(f.talker[0], 'G');
  EXPECT_EQ(f.talker[1], 'P');
  EXPECT_TRUE(f.has_time);
  EXPECT_EQ(f.hour, 21u);
  EXPECT_EQ(f.minute, 40u);
  EXPECT_DOUBLE_EQ(f.second, 42.0);
  EXPECT_TRUE(f.has_date);
  EXPECT_EQ(f.day, 16u);
  EXPECT_EQ(f.month, 3u);
  EXPECT_EQ(f.year, 2011u);
  EXPECT_EQ(f.status, 'A');
  EXPECT_EQ(f.mode, 'A');
  EXPECT_TRUE(f.fix_valid);
  ASSERT_TRUE(f.has_position);
  EXPECT_NEAR(f.latitude_deg, 37.0 + 8.3087 / 60.0, 1e-9);
  EXPECT_NEAR(f.longitude_deg, -(121.0 + 39.5146 / 60.0), 1e-9);  // west is negative
  EXPECT_TRUE(f.has_speed);
  EXPECT_DOUBLE_EQ(f.speed_knots, 0.0);
  EXPECT_TRUE(f.has_course);
  // 2011-03-16 21:40:42 UTC = 1300311642 s since the epoch.
  EXPECT_EQ(f.utc_ns(), 1'300'311'642'000'000'000);
  // 29 February of a leap year is a date; the parser checks the day against the month.
  auto leap = parse_vlp16_position(rmc_packet("GPRMC,000000,V,,,,,,,290224,,"));
  ASSERT_TRUE(leap) << leap.error().describe();
  EXPECT_EQ(leap->nmea.utc_ns(), 1'709'164'800'000'000'000);
}

TEST(Vlp16Position, EveryPpsStatus) {
  const std::string body = "GPRMC,000001,V,,,,,,,010120,,";
  const PpsStatus expected[] = {PpsStatus::kAbsent, PpsStatus::kSynchronizing, PpsStatus::kLocked,
                                PpsStatus::kError};
  const char* names[] = {"absent", "synchronizing", "locked", "error"};
  for (std::uint8_t s = 0; s < 4; ++s) {
    auto p = parse_vlp16_position(rmc_packet(body, s));
    ASSERT_TRUE(p) << p.error().describe();
    EXPECT_EQ(p->pps, expected[s]);
    EXPECT_STREQ(pps_status_name(p->pps), names[s]);
    EXPECT_FALSE(p->nmea.fix_valid);  // status V
    EXPECT_FALSE(p->nmea.has_position);
  }
  for (const int s : {4, 5, 0x80, 0xFF}) {
    const std::string e = error_of(rmc_packet(body, static_cast<std::uint8_t>(s)));
    EXPECT_NE(e.find("PPS status " + std::to_string(s)), std::string::npos) << e;
    EXPECT_NE(e.find("expected 0 (absent), 1 (synchronizing), 2 (locked) or 3 (error)"),
              std::string::npos)
        << e;
  }
}

TEST(Vlp16Position, AllFourHemispheres) {
  struct Case {
    const char *lat, *ns, *lon, *ew;
    double lat_deg, lon_deg;
  };
  const Case cases[] = {
      {"4807.0380", "N", "01131.0000", "E", 48.0 + 7.038 / 60.0, 11.0 + 31.0 / 60.0},
      {"3351.5230", "S", "15112.6410", "E", -(33.0 + 51.523 / 60.0), 151.0 + 12.641 / 60.0},
      {"2254.0600", "S", "04310.2200", "W", -(22.0 + 54.06 / 60.0), -(43.0 + 10.22 / 60.0)},
      {"6408.0000", "N", "02157.0000", "W", 64.0 + 8.0 / 60.0, -(21.0 + 57.0 / 60.0)},
      {"0000.0000", "N", "00000.0000", "E", 0.0, 0.0},
      {"9000.0000", "S", "18000.0000", "W", -90.0, -180.0},
  };
  for (const Case& c : cases) {
    const std::string rmc = std::string("GPRMC,123519.25,A,") + c.lat + "," + c.ns + "," + c.lon +
                            "," + c.ew + ",022.4,084.4,230394,003.1,W";
    auto p = parse_vlp16_position(rmc_packet(rmc));
    ASSERT_TRUE(p) << rmc << ": " << p.error().describe();
    EXPECT_NEAR(p->nmea.latitude_deg, c.lat_deg, 1e-9) << rmc;
    EXPECT_NEAR(p->nmea.longitude_deg, c.lon_deg, 1e-9) << rmc;
    EXPECT_DOUBLE_EQ(p->nmea.second, 19.25);
    EXPECT_NEAR(p->nmea.speed_knots, 22.4, 1e-12);
    EXPECT_NEAR(p->nmea.speed_mps, 22.4 * 1852.0 / 3600.0, 1e-9);
    EXPECT_NEAR(p->nmea.course_deg, 84.4, 1e-12);
    EXPECT_EQ(p->nmea.year, 1994u);
    EXPECT_TRUE(p->nmea.fix_valid);
    EXPECT_EQ(p->nmea.mode, '\0');  // NMEA 2.x without mode field
    // The same place in a GGA sentence (newer firmware), talker GN.
    const std::string gga = std::string("GNGGA,123519,") + c.lat + "," + c.ns + "," + c.lon + "," +
                            c.ew + ",1,08,0.9,-12.5,M,46.9,M,,";
    auto g = parse_vlp16_position(rmc_packet(gga));
    ASSERT_TRUE(g) << gga << ": " << g.error().describe();
    EXPECT_EQ(g->nmea.sentence, NmeaSentence::kGga);
    EXPECT_EQ(g->nmea.talker[1], 'N');
    EXPECT_NEAR(g->nmea.latitude_deg, c.lat_deg, 1e-9);
    EXPECT_NEAR(g->nmea.longitude_deg, c.lon_deg, 1e-9);
    EXPECT_EQ(g->nmea.quality, 1u);
    EXPECT_EQ(g->nmea.satellites, 8u);
    EXPECT_DOUBLE_EQ(g->nmea.altitude_m, -12.5);
    EXPECT_TRUE(g->nmea.fix_valid);
    EXPECT_FALSE(g->nmea.has_utc());  // GGA has no date
  }
}

TEST(Vlp16Position, NoGpsAttachedIsAnEmptyValidPacket) {
  auto p = parse_vlp16_position(position_packet(12345, 0, ""));
  ASSERT_TRUE(p) << p.error().describe();
  EXPECT_EQ(p->timestamp_us, 12345u);
  EXPECT_EQ(p->pps, PpsStatus::kAbsent);
  EXPECT_EQ(p->nmea.sentence, NmeaSentence::kNone);
  EXPECT_FALSE(p->nmea.fix_valid);
  EXPECT_TRUE(p->sentence().empty());
}

TEST(Vlp16Position, ModeNAndStatusVAreNotValidFixes) {
  auto n =
      parse_vlp16_position(rmc_packet("GPRMC,010203,A,4807.038,N,01131.000,E,0.0,0.0,010125,,,N"));
  ASSERT_TRUE(n) << n.error().describe();
  EXPECT_EQ(n->nmea.mode, 'N');
  EXPECT_FALSE(n->nmea.fix_valid);
  auto v =
      parse_vlp16_position(rmc_packet("GPRMC,010203,V,4807.038,N,01131.000,E,0.0,0.0,010125,,"));
  ASSERT_TRUE(v) << v.error().describe();
  EXPECT_TRUE(v->nmea.has_position);
  EXPECT_FALSE(v->nmea.fix_valid);
  auto g = parse_vlp16_position(rmc_packet("GPGGA,010203,,,,,0,00,,,M,,M,,"));
  ASSERT_TRUE(g) << g.error().describe();
  EXPECT_FALSE(g->nmea.fix_valid);
  EXPECT_FALSE(g->nmea.has_altitude);
}

TEST(Vlp16Position, AcceptsLowerCaseChecksumAndNoCrLf) {
  const std::string body = "GPRMC,214042,A,3708.3087,N,12139.5146,W,000.0,000.0,160311,014.8,E,A";
  std::string s = with_checksum(body);
  std::string lower = s;
  for (std::size_t i = lower.size() - 2; i < lower.size(); ++i) {
    lower[i] = static_cast<char>(std::tolower(static_cast<unsigned char>(lower[i])));
  }
  EXPECT_TRUE(parse_vlp16_position(position_packet(1, 2, lower + "\r\n")));
  EXPECT_TRUE(parse_vlp16_position(position_packet(1, 2, s)));
}

TEST(Vlp16Position, ChecksumFailureNamesBothSums) {
  const std::string body = "GPRMC,214042,A,3708.3087,N,12139.5146,W,000.0,000.0,160311,014.8,E,A";
  std::string s = with_checksum(body);
  // One changed digit of latitude: the stated checksum no longer matches.
  std::string tampered = s;
  tampered[tampered.find("3708")] = '4';
  const std::string e = error_of(position_packet(1, 2, tampered + "\r\n"));
  EXPECT_NE(e.find("NMEA checksum: sentence says 0x" + s.substr(s.size() - 2)), std::string::npos)
      << e;
  EXPECT_NE(e.find("position packet: "), std::string::npos) << e;
  // A wrong checksum digit.
  std::string wrong = s;
  wrong[wrong.size() - 1] = wrong[wrong.size() - 1] == '0' ? '1' : '0';
  EXPECT_NE(error_of(position_packet(1, 2, wrong)).find("NMEA checksum"), std::string::npos);
  // Not hex, missing, or not at the end.
  EXPECT_NE(error_of(position_packet(1, 2, "$" + body + "*ZZ")).find("expected two hex digits"),
            std::string::npos);
  EXPECT_NE(error_of(position_packet(1, 2, "$" + body + "\r\n")).find("expected '*'"),
            std::string::npos);
  EXPECT_NE(error_of(position_packet(1, 2, s + "X")).find("expected '*'"), std::string::npos);
}

TEST(Vlp16Position, TruncatedAndOversizedPacketsAreRefused) {
  const Bytes full = rmc_packet("GPRMC,214042,A,3708.3087,N,12139.5146,W,0,0,160311,,");
  for (const std::size_t n : {0u, 1u, 198u, 202u, 206u, 300u, 511u}) {
    const Bytes cut(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(n));
    const std::string e = error_of(cut);
    EXPECT_NE(e.find("size " + std::to_string(n) + " bytes, expected 512"), std::string::npos) << e;
  }
  Bytes longer = full;
  longer.push_back(std::byte{0});
  EXPECT_NE(error_of(longer).find("size 513 bytes"), std::string::npos);
  // A data packet on the position port.
  EXPECT_NE(error_of(Bytes(1206, std::byte{0xFF})).find("size 1206"), std::string::npos);
  // A sentence cut by the sender (no checksum at the end) is refused, not read past.
  const std::string s = with_checksum("GPRMC,214042,A,3708.3087,N,12139.5146,W,0,0,160311,,");
  EXPECT_NE(error_of(position_packet(1, 2, s.substr(0, 30))).find("expected '*'"),
            std::string::npos);
  // A sentence filling the whole area (306 bytes) without a null byte: parsed within bounds.
  std::string fill = "GPRMC,214042,A,3708.3087,N,12139.5146,W,0,0,160311,,";
  EXPECT_FALSE(parse_vlp16_position(position_packet(1, 2, fill + std::string(300, 'x'))));
}

TEST(Vlp16Position, MalformedFieldsAreNamed) {
  struct Case {
    std::string body;
    std::string expected;  // a part of the error
  };
  const std::vector<Case> cases = {
      {"GPGSV,3,1,11,03,03,111,00", "$GPGSV: expected $GPRMC or $GPGGA"},
      {"XXRMC,214042,A,3708.3087,N,12139.5146,W,0,0,160311,,", "$XXRMC: expected"},
      {"GPRMC,214042,A,3708.3087,N", "fields, expected at least 9"},
      {"GPRMC,254042,A,3708.3087,N,12139.5146,W,0,0,160311,,", "field 1 (UTC time) \"254042\""},
      {"GPRMC,2140,A,3708.3087,N,12139.5146,W,0,0,160311,,", "field 1 (UTC time)"},
      {"GPRMC,214042,X,3708.3087,N,12139.5146,W,0,0,160311,,",
       "field 2 (status) \"X\": expected A (valid) or V"},
      {"GPRMC,214042,A,3768.3087,N,12139.5146,W,0,0,160311,,", "field 3 (latitude) \"3768.3087\""},
      {"GPRMC,214042,A,9108.3087,N,12139.5146,W,0,0,160311,,", "at most 90 degrees"},
      {"GPRMC,214042,A,37083087,N,12139.5146,W,0,0,160311,,", "ddmm.mmmm"},
      {"GPRMC,214042,A,3708.3087,Q,12139.5146,W,0,0,160311,,",
       "field 4 (N/S) \"Q\": expected N or S"},
      {"GPRMC,214042,A,3708.3087,N,1213.5146,W,0,0,160311,,", "field 5 (longitude)"},
      {"GPRMC,214042,A,3708.3087,N,18139.5146,W,0,0,160311,,", "at most 180 degrees"},
      {"GPRMC,214042,A,3708.3087,N,12139.5146,,0,0,160311,,",
       "field 6 (E/W) \"\": expected E or W"},
      {"GPRMC,214042,A,3708.3087,N,,,0,0,160311,,", "a latitude and a longitude, or neither"},
      {"GPRMC,214042,A,,,,,0,0,160311,,",
       "field 3 (latitude) \"\": expected a position with status A"},
      {"GPRMC,214042,A,3708.3087,N,12139.5146,W,-1,0,160311,,", "field 7 (speed (knots))"},
      {"GPRMC,214042,A,3708.3087,N,12139.5146,W,0,361,160311,,", "field 8 (course (deg))"},
      {"GPRMC,214042,A,3708.3087,N,12139.5146,W,0,0,161311,,", "field 9 (date) \"161311\""},
      {"GPRMC,214042,A,3708.3087,N,12139.5146,W,0,0,1603,,", "field 9 (date)"},
      {"GPRMC,214042,A,3708.3087,N,12139.5146,W,0,0,300224,,", "field 9 (date) \"300224\""},
      {"GPRMC,214042,A,3708.3087,N,12139.5146,W,0,0,290223,,", "a day of the month"},
      {"GPRMC,214042,A,3708.3087,N,12139.5146,W,0,0,160311,,,AB", "field 12 (mode)"},
      {"GPGGA,214042,3708.3087,N,12139.5146,W,9,08,0.9,10,M,0,M,,", "field 6 (quality) \"9\""},
      {"GPGGA,214042,3708.3087,N,12139.5146,W,1,x,0.9,10,M,0,M,,", "field 7 (satellites)"},
      {"GPGGA,214042,3708.3087,N,12139.5146,W,1,08,0.9,ten,M,0,M,,", "field 9 (altitude)"},
      {"GPGGA,214042,,,,,1,08,0.9,10,M,0,M,,", "expected a position with quality above 0"},
  };
  for (const Case& c : cases) {
    const std::string e = error_of(rmc_packet(c.body));
    EXPECT_NE(e.find(c.expected), std::string::npos) << c.body << "\n  error: " << e;
    EXPECT_EQ(e.rfind("position packet: ", 0), 0u) << e;
  }
  auto unknown = parse_vlp16_position(rmc_packet("GPGSV,3,1,11"));
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, ErrorCode::kUnsupported);
}

TEST(Vlp16Position, MalformedPacketFieldsAreNamed) {
  const std::string s = with_checksum("GPRMC,214042,A,3708.3087,N,12139.5146,W,0,0,160311,,");
  EXPECT_NE(error_of(position_packet(3'600'000'000u, 2, s)).find("timestamp 3600000000 us"),
            std::string::npos);
  EXPECT_TRUE(parse_vlp16_position(position_packet(3'599'999'999u, 2, s)));
  // Garbage after the sentence's null byte.
  Bytes b = position_packet(1, 2, s + "\r\n");
  b[500] = std::byte{0x41};
  EXPECT_NE(error_of(b).find("byte 500 is 0x41 after the end of the NMEA sentence"),
            std::string::npos);
  // No '$'.
  EXPECT_NE(error_of(position_packet(1, 2, s.substr(1))).find("expected '$' first"),
            std::string::npos);
  // A control character inside the sentence (the checksum covers it).
  EXPECT_NE(error_of(position_packet(1, 2, with_checksum("GPRMC,21\t042,A,,,,,,,,,")))
                .find("expected printable ASCII"),
            std::string::npos);
}

TEST(Vlp16Position, ParsingAValidPacketAllocatesNothing) {
  const Bytes b =
      rmc_packet("GPRMC,214042,A,3708.3087,N,12139.5146,W,000.0,000.0,160311,014.8,E,A");
  bool ok = false;
  EXPECT_EQ(
      alloc_guard::count_allocations([&] { ok = static_cast<bool>(parse_vlp16_position(b)); }), 0u);
  EXPECT_TRUE(ok);
}

// The committed fuzz seeds (tests/fuzz/corpus/vlp16_position/) are what their names say.
TEST(Vlp16Position, CommittedFuzzSeedsParseAsNamed) {
  const std::string dir = std::string(SYLVA_SOURCE_DIR) + "/tests/fuzz/corpus/vlp16_position/";
  const auto read = [&](const std::string& name) {
    Bytes b(512);
    std::FILE* f = std::fopen((dir + name).c_str(), "rb");
    EXPECT_NE(f, nullptr) << dir + name;
    if (f == nullptr) return Bytes{};
    b.resize(std::fread(b.data(), 1, b.size() + 1, f));
    std::fclose(f);
    return b;
  };
  auto nw = parse_vlp16_position(read("rmc_locked_nw"));
  ASSERT_TRUE(nw) << nw.error().describe();
  EXPECT_EQ(nw->pps, PpsStatus::kLocked);
  EXPECT_GT(nw->nmea.latitude_deg, 0.0);
  EXPECT_LT(nw->nmea.longitude_deg, 0.0);
  auto se = parse_vlp16_position(read("rmc_sync_se"));
  ASSERT_TRUE(se) << se.error().describe();
  EXPECT_EQ(se->pps, PpsStatus::kSynchronizing);
  EXPECT_LT(se->nmea.latitude_deg, 0.0);
  EXPECT_GT(se->nmea.longitude_deg, 0.0);
  EXPECT_EQ(se->nmea.mode, 'D');
  auto v = parse_vlp16_position(read("rmc_void_no_position"));
  ASSERT_TRUE(v) << v.error().describe();
  EXPECT_FALSE(v->nmea.fix_valid);
  auto g = parse_vlp16_position(read("gga_fix"));
  ASSERT_TRUE(g) << g.error().describe();
  EXPECT_EQ(g->nmea.sentence, NmeaSentence::kGga);
  EXPECT_DOUBLE_EQ(g->nmea.altitude_m, 545.4);
  auto e = parse_vlp16_position(read("no_gps_pps_error"));
  ASSERT_TRUE(e) << e.error().describe();
  EXPECT_EQ(e->pps, PpsStatus::kError);
  EXPECT_EQ(e->nmea.sentence, NmeaSentence::kNone);
  EXPECT_NE(error_of(read("bad_checksum")).find("NMEA checksum: sentence says 0x00"),
            std::string::npos);
}

}  // namespace
}  // namespace sylva::lidar
