// libFuzzer target: the restricted pickle interpreter must turn any input into a value tree or a clean
// ha2g::Error — never crash, hang, execute anything or allocate without bound.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "common/error.h"
#include "io/pickle.h"
#include "builders.h"
#include "seeds.h"

namespace {

using P = ha2g::craft::Pickle;

ha2g::fuzz::Seeds make_seeds() {
  ha2g::fuzz::Seeds s;
  {  // state dict: OrderedDict of two tensors sharing one storage
    P p;
    p.glob("collections", "OrderedDict").put(0).op(')').op('R').put(1).op('(');
    p.str("w").glob("torch._utils", "_rebuild_tensor_v2").put(2);
    p.op('(').op('(').str("storage").glob("torch", "FloatStorage").str("0").str("cpu").i(8).op('t').op('Q').put(3);
    p.i(0).i(2).i(3).op('\x86').i(3).i(1).op('\x86').op('\x89').get(0).op(')').op('R').op('t').op('R');
    p.str("v").get(2).op('(').get(3).i(2).i(3).op('\x85').i(2).op('\x85').op('\x89').get(0).op(')').op('R').op('t').op('R');
    p.op('u');
    s.push_back({"state_dict.pkl", p.done()});
  }
  {  // argparse.Namespace + numpy array
    P p;
    p.op('}').put(0).op('(').str("args").glob("argparse", "Namespace").op(')').op('\x81').op('}').str("hidden_size").i(48);
    p.str("mean").op(']').op('(').op('G').raw(std::string("\x3f\xd0\0\0\0\0\0\0", 8)).op('N').op('\x88').op('e').op('u').op('b');
    p.str("emb").glob("numpy.core.multiarray", "_reconstruct").glob("numpy", "ndarray").i(0).op('\x85');
    p.glob("_codecs", "encode").put(1).str("b").str("latin1").put(2).op('\x86').op('R').op('\x87').op('R');
    p.op('(').i(1).i(1).i(2).op('\x86').glob("numpy", "dtype").str("f4").op('\x89').op('\x88').op('\x87').op('R');
    p.op('(').i(3).str("<").op('N').op('N').op('N').op('J').raw("\xff\xff\xff\xff").op('J').raw("\xff\xff\xff\xff").i(0).op('t').op('b');
    p.op('\x89').get(1).str(std::string("\0\0\xc2\x80?\0\0\0\xc3\x80", 10)).get(2).op('\x86').op('R').op('t').op('b');
    p.op('u');
    s.push_back({"namespace_numpy.pkl", p.done()});
  }
  static const char nested[] = "\x80\x02]q\x00(K\x01}q\x01X\x01\x00\x00\x00kh\x00s)\x8a\x02\xff\x7f\x85" "e.";
  static const char proto4[] = "\x80\x04\x95\x0c\x00\x00\x00\x00\x00\x00\x00\x8c\x01" "a\x94\x8f\x94(K\x01\x90\x86\x94.";
  s.push_back({"nested.pkl", std::string(nested, sizeof nested - 1)});
  {  // hostile: a dict keyed by a 40-level doubling tuple, and the same tuple inside a list (to_json)
    P p;
    ha2g::craft::doubling_tuple(p, 40);
    p.op('}').get(40).op('N').op('s').op(']').get(40).op('a').op('\x86');
    s.push_back({"doubling_tuple.pkl", p.done()});
  }
  {  // hostile: one memoised string encoded again and again
    P p;
    p.glob("_codecs", "encode").put(1).str(std::string(4096, 'x')).str("latin1").op('\x86').put(2).op('0').op('0');
    for (int k = 0; k < 64; ++k) p.get(1).get(2).op('R').op('0');
    p.op('N');
    s.push_back({"codecs_repeat.pkl", p.done()});
  }
  s.push_back({"protocol4.pkl", std::string(proto4, sizeof proto4 - 1)});
  return s;
}

}  // namespace

HA2G_FUZZ_SEEDS(make_seeds)

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // The production limits and work budget (only storages are faked: they have no archive behind them here).
  ha2g::pickle::Options o;
  o.source = "fuzz.pkl";
  o.object_classes = {"argparse.Namespace"};
  o.load_storage = [](const ha2g::pickle::StorageRequest& rq) {
    if (rq.numel > (1 << 22)) ha2g::fail("fuzz", "storage larger than the fuzzer fakes");
    return torch::zeros({rq.numel}, torch::TensorOptions().dtype(rq.dtype));
  };
  try {
    ha2g::pickle::Tree t = ha2g::pickle::unpickle(std::string_view(reinterpret_cast<const char*>(data), size), o);
    (void)ha2g::pickle::describe(t.root());
    (void)ha2g::pickle::to_json(t.root()).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  } catch (const ha2g::Error&) {
  }
  return 0;
}
