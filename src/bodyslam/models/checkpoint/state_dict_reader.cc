#include "bodyslam/models/checkpoint/state_dict_reader.h"

#include <caffe2/serialize/inline_container.h>
#include <torch/torch.h>

#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <optional>
#include <system_error>

#include "bodyslam/core/error.h"

namespace bodyslam::checkpoint {
namespace {

// ---------------------------------------------------------------------------------------------
// Pickle values: just enough of Python's object model for torch checkpoints.
// ---------------------------------------------------------------------------------------------
// Values live in an arena owned by the unpickler's result and point at each other with raw
// pointers: a hostile pickle can build cycles (a list appended to itself through the memo) or
// nest a million tuples, which shared ownership would leak or tear down recursively (stack
// overflow); the arena frees them all iteratively.
struct Value;
using ValuePtr = Value*;

struct Value {
  enum class Kind {
    kNone,
    kBool,
    kInt,
    kFloat,
    kString,
    kBytes,
    kTuple,
    kList,
    kDict,
    kSet,
    kGlobal,   // a class or function named by `module` + `name`
    kObject,   // the result of calling a global we do not interpret (kept, never used)
    kStorage,  // a tensor storage from a persistent id
    kTensor,
    kMark,  // the MARK sentinel on the stack
  };
  Kind kind = Kind::kNone;
  bool b = false;
  int64_t i = 0;
  double f = 0.0;
  std::string s;                                       // kString/kBytes text; kGlobal module
  std::string name;                                    // kGlobal name
  std::vector<ValuePtr> items;                         // kTuple/kList/kSet, kObject args
  std::vector<std::pair<ValuePtr, ValuePtr>> entries;  // kDict, in insertion order
  ValuePtr callee;                                     // kObject: the global that was called
  at::Tensor tensor;                                   // kStorage (1-D, whole storage) or kTensor

  std::string GlobalName() const { return s + "." + name; }
};

const char* KindName(Value::Kind k) {
  switch (k) {
    case Value::Kind::kNone:
      return "None";
    case Value::Kind::kBool:
      return "bool";
    case Value::Kind::kInt:
      return "int";
    case Value::Kind::kFloat:
      return "float";
    case Value::Kind::kString:
      return "str";
    case Value::Kind::kBytes:
      return "bytes";
    case Value::Kind::kTuple:
      return "tuple";
    case Value::Kind::kList:
      return "list";
    case Value::Kind::kDict:
      return "dict";
    case Value::Kind::kSet:
      return "set";
    case Value::Kind::kGlobal:
      return "global";
    case Value::Kind::kObject:
      return "object";
    case Value::Kind::kStorage:
      return "storage";
    case Value::Kind::kTensor:
      return "tensor";
    case Value::Kind::kMark:
      return "mark";
  }
  return "?";
}

// Storage class name (torch.FloatStorage, ...) -> dtype.
std::optional<at::ScalarType> StorageDtype(const std::string& name) {
  static const std::map<std::string, at::ScalarType> kTypes = {
      {"FloatStorage", at::kFloat},
      {"DoubleStorage", at::kDouble},
      {"HalfStorage", at::kHalf},
      {"BFloat16Storage", at::kBFloat16},
      {"LongStorage", at::kLong},
      {"IntStorage", at::kInt},
      {"ShortStorage", at::kShort},
      {"CharStorage", at::kChar},
      {"ByteStorage", at::kByte},
      {"BoolStorage", at::kBool},
      {"ComplexFloatStorage", at::kComplexFloat},
      {"ComplexDoubleStorage", at::kComplexDouble},
  };
  const auto it = kTypes.find(name);
  if (it == kTypes.end()) return std::nullopt;
  return it->second;
}

// The pickle opcodes this reader interprets, named as Python's pickletools names them (protocols
// 2-5 as torch.save writes them, and LibTorch's torch::pickle_save).
namespace Op {
constexpr uint8_t kProto = 0x80;            // PROTO
constexpr uint8_t kFrame = 0x95;            // FRAME
constexpr uint8_t kStop = '.';              // STOP
constexpr uint8_t kMark = '(';              // MARK
constexpr uint8_t kEmptyDict = '}';         // EMPTY_DICT
constexpr uint8_t kEmptyList = ']';         // EMPTY_LIST
constexpr uint8_t kEmptyTuple = ')';        // EMPTY_TUPLE
constexpr uint8_t kEmptySet = 0x8f;         // EMPTY_SET
constexpr uint8_t kBinUnicode = 'X';        // BINUNICODE
constexpr uint8_t kShortBinUnicode = 0x8c;  // SHORT_BINUNICODE
constexpr uint8_t kBinUnicode8 = 0x8d;      // BINUNICODE8
constexpr uint8_t kBinString = 'T';         // BINSTRING
constexpr uint8_t kShortBinString = 'U';    // SHORT_BINSTRING
constexpr uint8_t kBinBytes = 'B';          // BINBYTES
constexpr uint8_t kShortBinBytes = 'C';     // SHORT_BINBYTES
constexpr uint8_t kBinBytes8 = 0x8e;        // BINBYTES8
constexpr uint8_t kBinInt = 'J';            // BININT
constexpr uint8_t kBinInt1 = 'K';           // BININT1
constexpr uint8_t kBinInt2 = 'M';           // BININT2
constexpr uint8_t kLong1 = 0x8a;            // LONG1
constexpr uint8_t kLong4 = 0x8b;            // LONG4
constexpr uint8_t kBinFloat = 'G';          // BINFLOAT
constexpr uint8_t kNone = 'N';              // NONE
constexpr uint8_t kNewTrue = 0x88;          // NEWTRUE
constexpr uint8_t kNewFalse = 0x89;         // NEWFALSE
constexpr uint8_t kTuple = 't';             // TUPLE
constexpr uint8_t kTuple1 = 0x85;           // TUPLE1
constexpr uint8_t kTuple2 = 0x86;           // TUPLE2
constexpr uint8_t kTuple3 = 0x87;           // TUPLE3
constexpr uint8_t kList = 'l';              // LIST
constexpr uint8_t kDict = 'd';              // DICT
constexpr uint8_t kGlobal = 'c';            // GLOBAL
constexpr uint8_t kStackGlobal = 0x93;      // STACK_GLOBAL
constexpr uint8_t kReduce = 'R';            // REDUCE
constexpr uint8_t kNewObj = 0x81;           // NEWOBJ
constexpr uint8_t kBuild = 'b';             // BUILD
constexpr uint8_t kBinPersId = 'Q';         // BINPERSID
constexpr uint8_t kBinPut = 'q';            // BINPUT
constexpr uint8_t kLongBinPut = 'r';        // LONG_BINPUT
constexpr uint8_t kMemoize = 0x94;          // MEMOIZE
constexpr uint8_t kBinGet = 'h';            // BINGET
constexpr uint8_t kLongBinGet = 'j';        // LONG_BINGET
constexpr uint8_t kSetItem = 's';           // SETITEM
constexpr uint8_t kSetItems = 'u';          // SETITEMS
constexpr uint8_t kAppend = 'a';            // APPEND
constexpr uint8_t kAppends = 'e';           // APPENDS
constexpr uint8_t kAddItems = 0x90;         // ADDITEMS
constexpr uint8_t kPop = '0';               // POP
constexpr uint8_t kDup = '2';               // DUP
constexpr uint8_t kPopMark = '1';           // POP_MARK
}  // namespace Op

// ---------------------------------------------------------------------------------------------
// The unpickler.
// ---------------------------------------------------------------------------------------------
class Unpickler {
 public:
  Unpickler(const std::string& file, const std::string& pickle_name, const char* data, size_t size,
            caffe2::serialize::PyTorchStreamReader* reader)
      : file_(file), pickle_name_(pickle_name), data_(data), size_(size), reader_(reader) {}

  // Every value Run() created (the result points into it); the caller keeps it alive.
  std::vector<std::unique_ptr<Value>> TakeArena() { return std::move(arena_); }

  ValuePtr Run() {
    while (true) {
      if (pos_ >= size_) Fail("ends before its STOP opcode (truncated pickle)");
      const size_t op_pos = pos_;
      const uint8_t op = ReadU8();
      switch (op) {
        case Op::kProto:
          ReadU8();
          break;
        case Op::kFrame:
          ReadBytes(8);  // the frame's length only: its data follows inline
          break;
        case Op::kStop: {
          if (stack_.size() != 1) Fail("STOP with ", stack_.size(), " values on the stack");
          return Pop();
        }
        case Op::kMark:
          Push(Make(Value::Kind::kMark));
          break;
        case Op::kEmptyDict:
          Push(Make(Value::Kind::kDict));
          break;
        case Op::kEmptyList:
          Push(Make(Value::Kind::kList));
          break;
        case Op::kEmptyTuple:
          Push(Make(Value::Kind::kTuple));
          break;
        case Op::kEmptySet:
          Push(Make(Value::Kind::kSet));
          break;
        case Op::kBinUnicode:
          PushString(ReadU32(), Value::Kind::kString);
          break;
        case Op::kShortBinUnicode:
          PushString(ReadU8(), Value::Kind::kString);
          break;
        case Op::kBinUnicode8:
          PushString(ReadU64(), Value::Kind::kString);
          break;
        case Op::kBinString:
          PushString(ReadU32(), Value::Kind::kString);
          break;
        case Op::kShortBinString:
          PushString(ReadU8(), Value::Kind::kString);
          break;
        case Op::kBinBytes:
          PushString(ReadU32(), Value::Kind::kBytes);
          break;
        case Op::kShortBinBytes:
          PushString(ReadU8(), Value::Kind::kBytes);
          break;
        case Op::kBinBytes8:
          PushString(ReadU64(), Value::Kind::kBytes);
          break;
        case Op::kBinInt:
          PushInt(static_cast<int32_t>(ReadU32()));
          break;
        case Op::kBinInt1:
          PushInt(ReadU8());
          break;
        case Op::kBinInt2:
          PushInt(ReadU16());
          break;
        case Op::kLong1:
          PushLong(ReadU8());
          break;
        case Op::kLong4:
          PushLong(ReadU32());
          break;
        case Op::kBinFloat: {
          const char* p = ReadBytes(8);
          uint64_t bits = 0;
          for (int k = 0; k < 8; ++k) bits = (bits << 8) | static_cast<uint8_t>(p[k]);
          auto v = Make(Value::Kind::kFloat);
          std::memcpy(&v->f, &bits, sizeof(double));
          Push(v);
          break;
        }
        case Op::kNone:
          Push(Make(Value::Kind::kNone));
          break;
        case Op::kNewTrue:
        case Op::kNewFalse: {
          auto v = Make(Value::Kind::kBool);
          v->b = op == Op::kNewTrue;
          Push(v);
          break;
        }
        case Op::kTuple: {
          auto v = Make(Value::Kind::kTuple);
          v->items = PopToMark();
          Push(v);
          break;
        }
        case Op::kTuple1:
        case Op::kTuple2:
        case Op::kTuple3: {  // TUPLE1/2/3
          const size_t n = op - Op::kTuple1 + 1;
          auto v = Make(Value::Kind::kTuple);
          v->items.resize(n);
          for (size_t k = n; k-- > 0;) v->items[k] = Pop();
          Push(v);
          break;
        }
        case Op::kList: {
          auto v = Make(Value::Kind::kList);
          v->items = PopToMark();
          Push(v);
          break;
        }
        case Op::kDict: {
          auto v = Make(Value::Kind::kDict);
          const auto items = PopToMark();
          if (items.size() % 2 != 0) Fail("DICT with an odd number of items");
          for (size_t k = 0; k < items.size(); k += 2)
            v->entries.emplace_back(items[k], items[k + 1]);
          Push(v);
          break;
        }
        case Op::kGlobal: {
          auto v = Make(Value::Kind::kGlobal);
          v->s = ReadLine();
          v->name = ReadLine();
          Push(v);
          break;
        }
        case Op::kStackGlobal: {
          auto name = Pop();
          auto module = Pop();
          if (name->kind != Value::Kind::kString || module->kind != Value::Kind::kString) {
            Fail("STACK_GLOBAL without two strings");
          }
          auto v = Make(Value::Kind::kGlobal);
          v->s = module->s;
          v->name = name->s;
          Push(v);
          break;
        }
        case Op::kReduce: {
          auto args = Pop();
          auto callee = Pop();
          Push(Call(callee, args));
          break;
        }
        case Op::kNewObj: {
          auto args = Pop();
          auto cls = Pop();
          Push(Call(cls, args));
          break;
        }
        case Op::kBuild: {
          Pop();  // the state: OrderedDict._metadata and the like, not needed
          if (stack_.empty()) Fail("BUILD on an empty stack");
          break;
        }
        case Op::kBinPersId:
          Push(PersistentLoad(Pop()));
          break;
        case Op::kBinPut:
          memo_[ReadU8()] = Top();
          break;
        case Op::kLongBinPut:
          memo_[ReadU32()] = Top();
          break;
        case Op::kMemoize:
          memo_[memo_.size()] = Top();
          break;
        case Op::kBinGet:
          Push(MemoGet(ReadU8()));
          break;
        case Op::kLongBinGet:
          Push(MemoGet(ReadU32()));
          break;
        case Op::kSetItem: {
          auto value = Pop();
          auto key = Pop();
          DictOf(Top())->entries.emplace_back(key, value);
          break;
        }
        case Op::kSetItems: {
          const auto items = PopToMark();
          if (items.size() % 2 != 0) Fail("SETITEMS with an odd number of items");
          auto dict = DictOf(Top());
          for (size_t k = 0; k < items.size(); k += 2)
            dict->entries.emplace_back(items[k], items[k + 1]);
          break;
        }
        case Op::kAppend: {
          auto value = Pop();
          ListOf(Top())->items.push_back(value);
          break;
        }
        case Op::kAppends:
        case Op::kAddItems: {
          const auto items = PopToMark();
          auto list = ListOf(Top());
          list->items.insert(list->items.end(), items.begin(), items.end());
          break;
        }
        case Op::kPop:
          Pop();
          break;
        case Op::kDup:
          Push(Top());
          break;
        case Op::kPopMark:
          PopToMark();
          break;
        default:
          Fail("unsupported pickle opcode 0x", Hex(op), " at byte ", op_pos);
      }
    }
  }

 private:
  ValuePtr Make(Value::Kind k) {
    arena_.push_back(std::make_unique<Value>());
    arena_.back()->kind = k;
    return arena_.back().get();
  }

  template <typename... Args>
  [[noreturn]] void Fail(const Args&... args) const {
    throw Error(Str(file_, ": ", pickle_name_, ": ", args...));
  }
  static std::string Hex(uint8_t v) {
    static const char* kDigits = "0123456789abcdef";
    return {kDigits[v >> 4], kDigits[v & 15]};
  }

  const char* ReadBytes(size_t n) {
    if (n > size_ - pos_) Fail("ends inside an opcode argument (truncated pickle)");
    const char* p = data_ + pos_;
    pos_ += n;
    return p;
  }
  uint8_t ReadU8() { return static_cast<uint8_t>(*ReadBytes(1)); }
  uint64_t ReadLE(size_t n) {
    const char* p = ReadBytes(n);
    uint64_t v = 0;
    for (size_t k = n; k-- > 0;) v = (v << 8) | static_cast<uint8_t>(p[k]);
    return v;
  }
  uint16_t ReadU16() { return static_cast<uint16_t>(ReadLE(2)); }
  uint32_t ReadU32() { return static_cast<uint32_t>(ReadLE(4)); }
  uint64_t ReadU64() { return ReadLE(8); }
  std::string ReadLine() {
    const size_t start = pos_;
    while (pos_ < size_ && data_[pos_] != '\n') ++pos_;
    if (pos_ >= size_) Fail("ends inside a GLOBAL name (truncated pickle)");
    std::string line(data_ + start, pos_ - start);
    ++pos_;
    return line;
  }

  void Push(ValuePtr v) { stack_.push_back(std::move(v)); }
  ValuePtr Pop() {
    if (stack_.empty()) Fail("pops an empty stack (corrupt pickle)");
    auto v = std::move(stack_.back());
    stack_.pop_back();
    if (v->kind == Value::Kind::kMark) Fail("pops a MARK as a value (corrupt pickle)");
    return v;
  }
  const ValuePtr& Top() {
    if (stack_.empty() || stack_.back()->kind == Value::Kind::kMark)
      Fail("needs a value on the stack");
    return stack_.back();
  }
  std::vector<ValuePtr> PopToMark() {
    size_t k = stack_.size();
    while (k > 0 && stack_[k - 1]->kind != Value::Kind::kMark) --k;
    if (k == 0) Fail("has no MARK to pop to (corrupt pickle)");
    std::vector<ValuePtr> items(stack_.begin() + k, stack_.end());
    stack_.resize(k - 1);
    return items;
  }
  ValuePtr MemoGet(uint64_t id) {
    const auto it = memo_.find(id);
    if (it == memo_.end()) Fail("reads memo slot ", id, " that was never written");
    return it->second;
  }
  ValuePtr DictOf(const ValuePtr& v) {
    if (v->kind != Value::Kind::kDict) Fail("SETITEM(S) on a ", KindName(v->kind), ", not a dict");
    return v;
  }
  ValuePtr ListOf(const ValuePtr& v) {
    if (v->kind != Value::Kind::kList && v->kind != Value::Kind::kSet) {
      Fail("APPEND(S) on a ", KindName(v->kind), ", not a list");
    }
    return v;
  }
  void PushString(uint64_t n, Value::Kind kind) {
    auto v = Make(kind);
    const char* p = ReadBytes(n);
    v->s.assign(p, n);
    Push(v);
  }
  void PushInt(int64_t i) {
    auto v = Make(Value::Kind::kInt);
    v->i = i;
    Push(v);
  }
  void PushLong(uint64_t n) {
    const char* p = ReadBytes(n);
    if (n > 8) Fail("integer of ", n, " bytes does not fit 64 bits");
    uint64_t u = 0;
    for (size_t k = n; k-- > 0;) u = (u << 8) | static_cast<uint8_t>(p[k]);
    if (n > 0 && n < 8 && (static_cast<uint8_t>(p[n - 1]) & 0x80)) u |= ~uint64_t{0} << (8 * n);
    PushInt(static_cast<int64_t>(u));
  }

  static std::vector<int64_t> IntTuple(const ValuePtr& v, bool* ok) {
    std::vector<int64_t> out;
    *ok = v->kind == Value::Kind::kTuple || v->kind == Value::Kind::kList;
    if (!*ok) return out;
    for (const auto& item : v->items) {
      if (item->kind != Value::Kind::kInt) {
        *ok = false;
        return out;
      }
      out.push_back(item->i);
    }
    return out;
  }

  // Calls a global: the torch rebuild functions and OrderedDict are interpreted; anything else
  // becomes an opaque object (fine as long as nobody asks for it as a tensor).
  ValuePtr Call(const ValuePtr& callee, const ValuePtr& args) {
    if (callee->kind != Value::Kind::kGlobal) Fail("REDUCE on a ", KindName(callee->kind));
    if (args->kind != Value::Kind::kTuple)
      Fail("REDUCE of ", callee->GlobalName(), " without an argument tuple");
    const std::string g = callee->GlobalName();
    if (g == "collections.OrderedDict" || g == "builtins.dict" || g == "__builtin__.dict") {
      if (!args->items.empty()) Fail(g, " called with arguments (unsupported)");
      return Make(Value::Kind::kDict);
    }
    // LibTorch's pickler (torch::pickle_save) tags containers with their TorchScript type.
    if (g == "torch.jit._pickle.restore_type_tag" || g.rfind("torch.jit._pickle.build_", 0) == 0) {
      if (args->items.empty()) Fail(g, " without arguments");
      return args->items[0];
    }
    if (g == "torch._utils._rebuild_tensor_v2" || g == "torch._utils._rebuild_tensor") {
      if (args->items.size() < 4) Fail(g, " with ", args->items.size(), " arguments");
      const auto& storage = args->items[0];
      if (storage->kind != Value::Kind::kStorage)
        Fail(g, " whose first argument is a ", KindName(storage->kind));
      if (args->items[1]->kind != Value::Kind::kInt) Fail(g, " with a non-integer storage offset");
      bool ok_size = false, ok_stride = false;
      const auto sizes = IntTuple(args->items[2], &ok_size);
      const auto strides = IntTuple(args->items[3], &ok_stride);
      if (!ok_size || !ok_stride || sizes.size() != strides.size())
        Fail(g, " with malformed sizes/strides");
      const int64_t offset = args->items[1]->i;
      // Bounds check: the furthest element must lie inside the storage.
      // (int64 overflow checked: huge sizes or strides must not wrap around into range.)
      int64_t last = offset, count = 1;
      bool empty = false, overflow = false;
      for (size_t k = 0; k < sizes.size(); ++k) {
        if (sizes[k] < 0 || strides[k] < 0) Fail(g, " with negative sizes/strides");
        int64_t span = 0;
        overflow = overflow || __builtin_mul_overflow(count, sizes[k], &count);
        if (sizes[k] == 0)
          empty = true;
        else if (__builtin_mul_overflow(sizes[k] - 1, strides[k], &span) ||
                 __builtin_add_overflow(last, span, &last))
          overflow = true;
      }
      const int64_t numel = storage->tensor.numel();
      if (overflow) Fail(g, ": tensor sizes/strides overflow 64-bit indexing");
      if (offset < 0 || (!empty && last >= numel)) {
        Fail(g, ": tensor view (offset ", offset, ", last element ", last,
             ") lies outside its storage of ", numel, " elements");
      }
      auto v = Make(Value::Kind::kTensor);
      v->tensor = storage->tensor.as_strided(sizes, strides, offset);
      return v;
    }
    if (g == "torch._utils._rebuild_parameter" ||
        g == "torch._utils._rebuild_parameter_with_state") {
      if (args->items.empty() || args->items[0]->kind != Value::Kind::kTensor)
        Fail(g, " without a tensor");
      return args->items[0];
    }
    auto v = Make(Value::Kind::kObject);
    v->callee = callee;
    v->items = args->items;
    return v;
  }

  // ('storage', storage_type, key, location, numel) -> the storage, read from data/<key>.
  ValuePtr PersistentLoad(const ValuePtr& pid) {
    if (pid->kind != Value::Kind::kTuple || pid->items.size() < 5 ||
        pid->items[0]->kind != Value::Kind::kString || pid->items[0]->s != "storage") {
      Fail("persistent id is not a ('storage', type, key, location, numel) record");
    }
    const auto& type = pid->items[1];
    const auto& key = pid->items[2];
    const auto& numel_v = pid->items[4];
    if (type->kind != Value::Kind::kGlobal || key->kind != Value::Kind::kString ||
        numel_v->kind != Value::Kind::kInt) {
      Fail("malformed storage record");
    }
    const auto dtype = StorageDtype(type->name);
    if (!dtype) Fail("unsupported storage type ", type->GlobalName());
    const auto cached = storages_.find(key->s);
    if (cached != storages_.end()) return cached->second;

    const std::string record = "data/" + key->s;
    if (!reader_->hasRecord(record))
      Fail("storage record ", record, " is missing from the archive");
    at::DataPtr data;
    size_t nbytes = 0;
    try {
      std::tie(data, nbytes) = reader_->getRecord(record);
    } catch (const c10::Error& e) {
      throw Error(Str(file_, ": cannot read record ", record, ": ", e.what_without_backtrace()));
    }
    const int64_t numel = numel_v->i;
    const size_t elem = c10::elementSize(*dtype);
    if (numel < 0 || static_cast<uint64_t>(numel) > nbytes / elem) {  // no overflow
      Fail("record ", record, " holds ", nbytes, " bytes, but the storage needs ", numel, " x ",
           elem);
    }
    auto holder = std::make_shared<at::DataPtr>(std::move(data));
    void* ptr = holder->get();
    auto v = Make(Value::Kind::kStorage);
    v->tensor = torch::from_blob(
        ptr, {numel}, [holder](void*) mutable { holder.reset(); },
        torch::TensorOptions().dtype(*dtype));
    storages_[key->s] = v;
    return v;
  }

  std::string file_, pickle_name_;
  const char* data_;
  size_t size_;
  size_t pos_ = 0;
  caffe2::serialize::PyTorchStreamReader* reader_;
  std::vector<std::unique_ptr<Value>> arena_;
  std::vector<ValuePtr> stack_;
  std::map<uint64_t, ValuePtr> memo_;
  std::map<std::string, ValuePtr> storages_;
};

// The unpickled top-level object and the arena that owns it and everything it points at.
struct Pickle {
  std::vector<std::unique_ptr<Value>> arena;
  ValuePtr root = nullptr;
};

// Opens the archive and unpickles data.pkl.
Pickle LoadTopLevel(const std::filesystem::path& pt_file) {
  const std::string file = pt_file.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(pt_file, ec)) {
    throw Error(Str(file, ": no such checkpoint file"));
  }
  std::unique_ptr<caffe2::serialize::PyTorchStreamReader> reader;
  try {
    reader = std::make_unique<caffe2::serialize::PyTorchStreamReader>(file);
  } catch (const c10::Error& e) {
    throw Error(
        Str(file, ": not a readable PyTorch zip checkpoint (", e.what_without_backtrace(), ")"));
  }
  // The reader resolves names below the archive's own prefix (`archive/`, `<stem>/`, ...).
  if (!reader->hasRecord("data.pkl")) {
    throw Error(Str(file,
                    ": zip archive without a <prefix>/data.pkl record (not a torch.save file;"
                    " TorchScript archives and legacy formats are not supported)"));
  }
  at::DataPtr pickle;
  size_t nbytes = 0;
  try {
    std::tie(pickle, nbytes) = reader->getRecord("data.pkl");
  } catch (const c10::Error& e) {
    throw Error(Str(file, ": cannot read data.pkl: ", e.what_without_backtrace()));
  }
  try {
    Unpickler unpickler(file, "data.pkl", static_cast<const char*>(pickle.get()), nbytes,
                        reader.get());
    Pickle out;
    out.root = unpickler.Run();  // on a throw, ~Unpickler frees the arena
    out.arena = unpickler.TakeArena();
    return out;
  } catch (const c10::Error& e) {
    throw Error(Str(file, ": ", e.what_without_backtrace()));
  }
}

std::string KeyText(const ValuePtr& key) {
  return key->kind == Value::Kind::kString ? key->s : Str("<", KindName(key->kind), ">");
}

}  // namespace

NamedTensors ReadStateDict(const std::filesystem::path& pt_file, const std::string& entry) {
  const std::string file = pt_file.string();
  const Pickle pickle = LoadTopLevel(pt_file);
  ValuePtr top = pickle.root;
  ValuePtr dict = top;
  if (!entry.empty()) {
    if (top->kind != Value::Kind::kDict) {
      throw Error(Str(file, ": top-level object has type '", KindName(top->kind),
                      "', not a dict with '", entry, "'"));
    }
    dict = nullptr;
    std::string keys;
    for (const auto& [k, v] : top->entries) {
      keys += (keys.empty() ? "" : ", ") + KeyText(k);
      if (k->kind == Value::Kind::kString && k->s == entry) dict = v;
    }
    if (!dict)
      throw Error(Str(file, ": no '", entry, "' entry in the top-level dict (keys: ", keys, ")"));
  }
  if (dict->kind != Value::Kind::kDict) {
    throw Error(
        Str(file, ": '", entry, "' has type '", KindName(dict->kind), "', not a state dict"));
  }
  NamedTensors out;
  out.reserve(dict->entries.size());
  for (const auto& [k, v] : dict->entries) {
    if (k->kind != Value::Kind::kString)
      throw Error(Str(file, ": state dict key is a ", KindName(k->kind)));
    if (v->kind != Value::Kind::kTensor) {
      throw Error(Str(file, ": state dict entry '", k->s, "' has type '", KindName(v->kind), "'",
                      (v->kind == Value::Kind::kObject ? " (" + v->callee->GlobalName() + ")" : ""),
                      ", not a tensor"));
    }
    out.emplace_back(k->s, v->tensor);
  }
  return out;
}

std::vector<std::string> ReadTopLevelKeys(const std::filesystem::path& pt_file) {
  const Pickle pickle = LoadTopLevel(pt_file);
  ValuePtr top = pickle.root;
  if (top->kind != Value::Kind::kDict) {
    throw Error(Str(pt_file.string(), ": top-level object has type '", KindName(top->kind),
                    "', not a dict"));
  }
  std::vector<std::string> keys;
  for (const auto& [k, v] : top->entries) keys.push_back(KeyText(k));
  return keys;
}

}  // namespace bodyslam::checkpoint
