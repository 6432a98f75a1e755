// The io layer's bounds (bmm::io::ReadLimits): what a path is (directory, device, FIFO),
// the size limit of files and descriptors, the JSON nesting limit of every JSON reader and the CSV
// column limit of every CSV reader. Each case is an input that would crash, hang or exhaust memory
// without its bound.
#include "bmm/experiments/sweep.hpp"
#include "bmm/io/bingham_json.hpp"
#include "bmm/io/mixture_json.hpp"
#include "bmm/io/samples_csv.hpp"
#include "bmm/io/sequence.hpp"
#include "bmm/io/text.hpp"

#include "error_of.hpp"
#include "temp_dir.hpp"

#include <doctest/doctest.h>

#include <fcntl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace fs = std::filesystem;
using bmm::io::ReadLimits;

using bmm::test::invalid_argument_of;  // io::Error and read_sweep_config's errors
using bmm::test::TempDir;

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

const std::string kIdentityV = "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]";
const std::string kBingham = R"({"kappa": [-3, -2, -1], "V": )" + kIdentityV + "}";

// `depth` nested arrays: "[[...[]...]]".
std::string nested(std::size_t depth) { return std::string(depth, '[') + std::string(depth, ']'); }

// A valid Bingham / mixture whose nesting is exactly `depth`, through a field the reader ignores.
std::string bingham_with_depth(std::size_t depth) {
  return R"({"kappa": [-3, -2, -1], "V": )" + kIdentityV + R"(, "extra": )" + nested(depth - 1) + "}";
}
std::string mixture_with_depth(std::size_t depth) {
  // object > "components" array > component object > "extra": depth - 3 arrays
  return R"({"components": [{"weight": 1, "kappa": [-3, -2, -1], "V": )" + kIdentityV + R"(, "extra": )" +
         nested(depth - 3) + "}]}";
}

const std::vector<std::pair<std::string, std::function<void(const std::string&)>>>& json_readers() {
  static const std::vector<std::pair<std::string, std::function<void(const std::string&)>>> readers = {
      {"parse_bingham_json", [](const std::string& t) { (void)bmm::io::parse_bingham_json(t, "b.json"); }},
      {"parse_mixture_json", [](const std::string& t) { (void)bmm::io::parse_mixture_json(t, "m.json"); }},
      {"format_json", [](const std::string& t) { (void)bmm::io::format_json(t); }},
      {"read_sweep_config", [](const std::string& t) { (void)bmm::read_sweep_config(t, "grid.json", bmm::table1_grid()); }},
  };
  return readers;
}

}  // namespace

TEST_CASE("read_text_file: a directory, a device and a missing file are named as such") {
  TempDir dir;
  CHECK(contains(invalid_argument_of([&] { bmm::io::read_text_file(dir.path); }), ": is a directory, expected a file"));
  CHECK(invalid_argument_of([] { bmm::io::read_text_file("/dev/zero"); }) == "/dev/zero: is a device, expected a file");
  CHECK(invalid_argument_of([] { bmm::io::read_text_file("/dev/null"); }) == "/dev/null: is a device, expected a file");
  CHECK(contains(invalid_argument_of([&] { bmm::io::read_text_file(dir.path / "missing"); }), "cannot open (No such file"));
  // A Unix socket: open(2) fails with ENXIO; named as the device it is.
  const fs::path socket_path = dir.path / "sock";
  const int s = socket(AF_UNIX, SOCK_STREAM, 0);
  REQUIRE(s >= 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  REQUIRE(socket_path.string().size() < sizeof address.sun_path);
  std::strcpy(address.sun_path, socket_path.c_str());
  REQUIRE(bind(s, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0);
  CHECK(invalid_argument_of([&] { bmm::io::read_text_file(socket_path); }) == socket_path.string() + ": is a device, expected a file");
  close(s);
}

TEST_CASE("read_text_file: at the size limit accepted, one byte over refused without reading it") {
  TempDir dir;
  ReadLimits limits;
  limits.max_bytes = 1000;
  const fs::path at = dir.write("at", std::string(1000, 'a'));
  const fs::path over = dir.write("over", std::string(1001, 'a'));
  CHECK(bmm::io::read_text_file(at, limits).size() == 1000);
  CHECK(invalid_argument_of([&] { bmm::io::read_text_file(over, limits); }) ==
        over.string() + ": larger than the input limit of 1000 bytes (ReadLimits::max_bytes raises it)");
  limits.max_bytes_name = "BMM_MAX_INPUT_BYTES";
  CHECK(contains(invalid_argument_of([&] { bmm::io::read_text_file(over, limits); }), "(BMM_MAX_INPUT_BYTES raises it)"));
  // The readers pass their limits on.
  limits.max_bytes = 10;
  const auto samples = dir.write("s.csv", "w,x,y,z\n1,0,0,0\n");
  CHECK(contains(invalid_argument_of([&] { bmm::io::read_samples_csv(samples, limits); }), "larger than the input limit of 10"));
  CHECK(contains(invalid_argument_of([&] { bmm::io::read_rotation_sequence_csv(samples, limits); }), "input limit of 10"));
  CHECK(contains(invalid_argument_of([&] { bmm::io::read_view_sequence_csv(samples, limits); }), "input limit of 10"));
  CHECK(contains(invalid_argument_of([&] { bmm::io::read_directions_csv(samples, limits); }), "input limit of 10"));
  CHECK(contains(invalid_argument_of([&] { bmm::io::read_bingham_json(samples, limits); }), "input limit of 10"));
  CHECK(contains(invalid_argument_of([&] { bmm::io::read_mixture_json(samples, limits); }), "input limit of 10"));
}

TEST_CASE("read_text_fd: a stream stops at the limit (a pipe, /dev/zero)") {
  ReadLimits limits;
  limits.max_bytes = 100'000;
  int fds[2];
  REQUIRE(pipe(fds) == 0);
  const auto old = signal(SIGPIPE, SIG_IGN);
  std::thread writer([&] {
    const std::string chunk(4096, 'x');
    // Writes until the reader closes its end (EPIPE; SIGPIPE is ignored below).
    while (write(fds[1], chunk.data(), chunk.size()) > 0) {
    }
    close(fds[1]);
  });
  CHECK(invalid_argument_of([&] { bmm::io::read_text_fd(fds[0], "<stdin>", limits); }) ==
        "<stdin>: larger than the input limit of 100000 bytes (ReadLimits::max_bytes raises it)");
  close(fds[0]);
  writer.join();
  signal(SIGPIPE, old);

  const int zero = open("/dev/zero", O_RDONLY);
  REQUIRE(zero >= 0);
  CHECK(contains(invalid_argument_of([&] { bmm::io::read_text_fd(zero, "<stdin>", limits); }), "larger than the input limit"));
  close(zero);

  REQUIRE(pipe(fds) == 0);
  REQUIRE(write(fds[1], "abc", 3) == 3);
  close(fds[1]);
  CHECK(bmm::io::read_text_fd(fds[0], "<stdin>", limits) == "abc");
  close(fds[0]);
}

TEST_CASE("read_text_file: a FIFO without a writer ends after the wait, with a writer it is read") {
  TempDir dir;
  const fs::path fifo = dir.path / "fifo";
  REQUIRE(mkfifo(fifo.c_str(), 0600) == 0);
  ReadLimits limits;
  limits.fifo_wait = std::chrono::milliseconds(300);
  // Without a writer: the error after the wait (ending at all is the point; the time box is generous).
  const auto start = std::chrono::steady_clock::now();
  CHECK(invalid_argument_of([&] { bmm::io::read_text_file(fifo, limits); }) ==
        fifo.string() + ": no writer (or no data) on the FIFO after 300 ms");
  CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(60));

  // With a writer that shows up late (within the wait) and writes in pieces.
  limits.fifo_wait = std::chrono::seconds(30);
  std::thread writer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::ofstream out(fifo, std::ios::binary);
    for (int i = 0; i < 1000; ++i) out << "line " << i << "\n" << std::flush;
  });
  const std::string text = bmm::io::read_text_file(fifo, limits);
  writer.join();
  CHECK(text.substr(0, 7) == "line 0\n");
  CHECK(contains(text, "line 999\n"));

  // A writer that writes more than the limit: refused at the limit.
  limits.max_bytes = 5000;
  const auto old = signal(SIGPIPE, SIG_IGN);
  std::thread big([&] {
    const int fd = open(fifo.c_str(), O_WRONLY);
    const std::string chunk(1000, 'y');
    while (fd >= 0 && write(fd, chunk.data(), chunk.size()) > 0) {
    }
    if (fd >= 0) close(fd);
  });
  CHECK(contains(invalid_argument_of([&] { bmm::io::read_text_file(fifo, limits); }), "larger than the input limit of 5000 bytes"));
  big.join();
  signal(SIGPIPE, old);
}

TEST_CASE("JSON depth: 64 levels accepted, 65 refused before parsing, by every JSON reader") {
  // Depth 64 through an ignored field: valid for the Bingham and mixture readers.
  CHECK(bmm::io::parse_bingham_json(bingham_with_depth(64), "b.json").kappa()[0] == -3);
  CHECK(bmm::io::parse_mixture_json(mixture_with_depth(64), "m.json").size() == 1);
  CHECK_NOTHROW(bmm::io::format_json(nested(64)));
  // The sweep config has no ignored fields: at 64 the error is about the value, not the depth.
  const std::string config64 = R"({"kappa": )" + nested(63) + "}";
  const std::string e64 = invalid_argument_of([&] { bmm::read_sweep_config(config64, "grid.json", bmm::table1_grid()); });
  CHECK(contains(e64, "field \"kappa[0]\""));
  CHECK(!contains(e64, "nested"));

  // The object is level 1: level 65 is the 64th '[' of "extra" (bytes counted from 1).
  const std::string b65 = bingham_with_depth(65);
  CHECK(invalid_argument_of([&] { bmm::io::parse_bingham_json(b65, "b.json"); }) ==
        "b.json: JSON nested deeper than 64 levels at byte " + std::to_string(b65.find("\"extra\": ") + 9 + 64));
  CHECK(contains(invalid_argument_of([] { bmm::io::parse_mixture_json(mixture_with_depth(65), "m.json"); }),
                 "m.json: JSON nested deeper than 64 levels at byte "));
  CHECK(invalid_argument_of([] { bmm::io::format_json(nested(65)); }) == "format_json: JSON nested deeper than 64 levels at byte 65");
  // {"kappa": is 10 bytes; its 64th '[' is byte 74.
  CHECK(invalid_argument_of([] { bmm::read_sweep_config(R"({"kappa": )" + nested(64) + "}", "grid.json", bmm::table1_grid()); }) ==
        "grid.json: JSON nested deeper than 64 levels at byte 74");
  // A custom limit.
  ReadLimits limits;
  limits.max_json_depth = 2;  // kBingham is 3 deep: object > "V" > a column
  CHECK(contains(invalid_argument_of([&] { bmm::io::parse_bingham_json(kBingham, "b.json", limits); }), "deeper than 2 levels"));
  limits.max_json_depth = 3;
  CHECK(bmm::io::parse_bingham_json(kBingham, "b.json", limits).kappa()[2] == -1);
}

TEST_CASE("JSON depth: 100,000 open brackets and a deep ignored field are refused without a crash") {
  const std::string open(100'000, '[');
  for (const auto& reader : json_readers()) {
    const auto& read = reader.second;
    INFO(reader.first);
    CHECK(contains(invalid_argument_of([&] { read(open); }), "JSON nested deeper than 64 levels at byte 65"));
    CHECK(contains(invalid_argument_of([&] { read(nested(100'000)); }), "JSON nested deeper than 64 levels at byte 65"));
  }
  const std::string deep_field = R"({"components": [{"weight": 1, "kappa": [-3, -2, -1], "V": )" + kIdentityV +
                                 R"(, "ignored": )" + nested(50'000) + "}]}";
  CHECK(contains(invalid_argument_of([&] { bmm::io::parse_mixture_json(deep_field, "m.json"); }), "m.json: JSON nested deeper than 64"));
}

TEST_CASE("JSON depth: brackets inside strings do not count, escapes respected") {
  const std::string in_string = R"({"kappa": [-3, -2, -1], "V": )" + kIdentityV + R"(, "note": ")" +
                                std::string(1000, '[') + R"(\"[[[\\", "n2": "{{{{"})";
  CHECK(bmm::io::parse_bingham_json(in_string, "b.json").kappa()[1] == -2);
  CHECK_NOTHROW(bmm::io::check_json_depth(R"(["\"[[[[", "\\", [[1]]])", "x", 3));
  CHECK_THROWS_AS(bmm::io::check_json_depth(R"(["\\", [[[1]]]])", "x", 3), bmm::io::Error);
}

TEST_CASE("CSV columns: a header over the limit is refused before it is split, by every CSV reader") {
  const std::string wide(50'000'000, ',');  // 50,000,001 empty fields
  CHECK(invalid_argument_of([&] { bmm::io::parse_samples_csv(wide, "s.csv"); }) ==
        "s.csv:1: header: more than 4096 columns (the limit; expected w,x,y,z or w,x,y,z,weight (any order))");
  CHECK(invalid_argument_of([&] { bmm::io::parse_rotation_sequence_csv(wide, "r.csv"); }) ==
        "r.csv:1: header: more than 4096 columns (the limit; expected view,w,x,y,z)");
  CHECK(invalid_argument_of([&] { bmm::io::parse_view_sequence_csv(wide, "v.csv"); }) ==
        "v.csv:1: header: more than 4096 columns (the limit; expected view,cam_w,cam_x,cam_y,cam_z,p_0,...,p_{D-1})");
  CHECK(invalid_argument_of([&] { bmm::io::parse_directions_csv(wide, "d.csv"); }) ==
        "d.csv:1: header: more than 4096 columns (the limit; expected x,y,z)");
  CHECK(bmm::io::csv_field_count(wide) == 50'000'001);

  // A data line of millions of commas: split no further than one past the header's fields.
  const std::string row = "w,x,y,z\n1,0,0,0" + std::string(10'000'000, ',') + "\n";
  CHECK(invalid_argument_of([&] { bmm::io::parse_samples_csv(row, "s.csv"); }) == "s.csv:2: expected 4 fields (w,x,y,z), got 10000004");
  const std::string seq = "view,w,x,y,z\n0,1,0,0,0" + std::string(10'000'000, ',') + "\n";
  CHECK(contains(invalid_argument_of([&] { bmm::io::parse_rotation_sequence_csv(seq, "r.csv"); }),
                 "r.csv:2: column 6: unexpected extra field ''"));
}

TEST_CASE("CSV columns: a view sequence of 4096 columns (D = 4091) is read, 4097 refused") {
  const auto make = [](std::size_t D) {
    std::string text = "view,cam_w,cam_x,cam_y,cam_z";
    for (std::size_t d = 0; d < D; ++d) text += ",p_" + std::to_string(d);
    text += "\n0,1,0,0,0,1";
    for (std::size_t d = 1; d < D; ++d) text += ",0";
    return text + "\n";
  };
  const bmm::io::ViewSequence s = bmm::io::parse_view_sequence_csv(make(4091), "v.csv");
  CHECK(s.direction_count == 4091);
  CHECK(s.probabilities_of(0)[0] == 1);
  CHECK(contains(invalid_argument_of([&] { bmm::io::parse_view_sequence_csv(make(4092), "v.csv"); }),
                 "v.csv:1: header: more than 4096 columns"));
  ReadLimits limits;
  limits.max_csv_columns = 8000;
  CHECK(bmm::io::parse_view_sequence_csv(make(4092), "v.csv", limits).direction_count == 4092);
}
