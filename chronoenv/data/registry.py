"""The datasets `fetch` knows: each one's files (path inside the dataset folder, size, sha256)
and the URL its files are served from upstream.

Checksums: the sizes and sha256 digests below were computed with hashlib (`manifest_of`) from
the copies in the project's shared datasets directory, the data the project's tests and
reference values were computed on. They are real; a download that does not match them is
rejected.

URLs: this table was written on a machine without network access, so no URL in it has been
fetched. `greg_door_2016_min` and `tom_door_2013_min` point at the authors' GitHub
repositories, pinned to a commit seen in an offline index of public repositories; there the
sizes and last lines of the files compared (four and two of them) agree with the shared
copies, but the served sha256 are unverified. The other datasets have `upstream=None`: the
authors publish them (FreMEn / STRANDS pages of the Lincoln Centre for Autonomous Systems), but
their URLs could not be looked up here. A maintainer with network access must verify every URL
and checksum (`fetch` does it: a mismatch raises) and fill in the missing URLs.

Until then a mirror serves them: `fetch(..., base_url=...)` or the environment variable
CHRONOENV_MIRROR, laid out as `<mirror>/<name>/<path>`. That is the layout of the shared
datasets directory itself, so `file:///path/to/datasets` works as a mirror.

To add or update a dataset: `print(manifest_of(folder))` and paste the lines as its manifest.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from chronoenv.data._files import PathLike
from chronoenv.data.errors import DataNotFoundError
from chronoenv.utils.checks import integer
from predictors.safe_files import open_regular

_SHA256 = re.compile(r"[0-9a-f]{64}")
_CHUNK_BYTES = 1 << 20


@dataclass(frozen=True)
class DatasetFile:
    """One file of a dataset: `path` (POSIX, relative to the dataset folder), size, sha256."""

    path: str
    size: int
    sha256: str

    def __post_init__(self) -> None:
        if "\\" in self.path or any(part in ("", ".", "..") for part in self.path.split("/")):
            raise ValueError(
                f"path must be a relative POSIX path inside the dataset folder without '.' or "
                f"'..' parts, got {self.path!r}"
            )
        integer(self.size, f"size of {self.path}", 0)
        if not isinstance(self.sha256, str) or not _SHA256.fullmatch(self.sha256):
            raise ValueError(
                f"sha256 of {self.path} must be 64 lowercase hex digits, got {self.sha256!r}"
            )


@dataclass(frozen=True)
class Dataset:
    """A named dataset: its files, and the base URL upstream serves them under (None: unknown).

    The URL of a file is `upstream + "/" + file.path`.
    """

    name: str
    files: tuple[DatasetFile, ...]
    upstream: str | None
    description: str

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", self.name):
            raise ValueError(
                f"name must be one folder name of letters, digits, '_', '.', '-', got {self.name!r}"
            )
        if not self.files:
            raise ValueError(f"dataset {self.name} must list at least one file")
        paths = [file.path for file in self.files]
        duplicates = sorted({path for path in paths if paths.count(path) > 1})
        if duplicates:
            raise ValueError(f"dataset {self.name} lists {', '.join(duplicates)} more than once")

    @property
    def size(self) -> int:
        """The total size of the files in bytes."""
        return sum(file.size for file in self.files)


def sha256_of(path: PathLike) -> str:
    """The sha256 hex digest of a file's content, read in chunks; UnsafeFileError (an
    OSError) when it is not a regular file (a FIFO would hang the read)."""
    digest = hashlib.sha256()
    with open_regular(path) as stream:
        while chunk := stream.read(_CHUNK_BYTES):
            digest.update(chunk)
    return digest.hexdigest()


def manifest_of(directory: PathLike) -> str:
    """The manifest of every file under `directory`: one `<sha256> <size> <path>` line per
    file, sorted by path; what `parse_manifest` reads."""
    root = Path(directory).expanduser()
    if not root.is_dir():
        raise DataNotFoundError(f"dataset directory {root} does not exist")
    files = sorted(path for path in root.rglob("*") if path.is_file())
    return "".join(
        f"{sha256_of(path)} {path.stat().st_size} {path.relative_to(root).as_posix()}\n"
        for path in files
    )


def parse_manifest(text: str) -> tuple[DatasetFile, ...]:
    """The files of a manifest of `<sha256> <size> <path>` lines; blank lines are skipped.

    A malformed line raises ValueError naming its line number (1-based, in `text`).
    """
    files = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        fields = line.split(maxsplit=2)
        if len(fields) != 3 or not fields[1].isdecimal():
            raise ValueError(f"manifest line {number}: expected '<sha256> <size> <path>': {line!r}")
        sha256, size, path = fields
        try:
            files.append(DatasetFile(path, int(size), sha256))
        except ValueError as error:
            raise ValueError(f"manifest line {number}: {error}") from error
    return tuple(files)


def get_dataset(name: str, registry: Mapping[str, Dataset] | None = None) -> Dataset:
    """The dataset called `name` in `registry` (default: REGISTRY).

    An unknown name raises ValueError listing the known ones.
    """
    known = REGISTRY if registry is None else registry
    if name not in known:
        raise ValueError(f"unknown dataset {name!r}; known datasets: {', '.join(sorted(known))}")
    return known[name]


def _by_name(datasets: Iterable[Dataset]) -> dict[str, Dataset]:
    return {dataset.name: dataset for dataset in datasets}


REGISTRY: Mapping[str, Dataset] = _by_name(
    [
        Dataset(
            "greg_door_2016_min",
            description=(
                "one office door, open (1) / closed (0) every minute, Lincoln 2016: 10 weeks of "
                "training, 6 test weeks (warped-hypertime paper, RA-L 2019)"
            ),
            upstream=(
                "https://raw.githubusercontent.com/gestom/hypertime/"
                "2e15d3f16fc2cfa04e0bc671467a63b6c9ac3e99/data/greg_door_2016_min"
            ),
            files=parse_manifest(
                """
a29339d3e2de050df7fb9d65a9f0436ec3764c82e448df4c1579c99616c310af 192960 test_data_0.txt
fc4a76afa49a006c311eb8b21fffc1084a388dffd5ad6b922c8b1356b1775428 20162 test_data_1.txt
bd4574b4fe54b7bd9d736df3ae3c986b5d985d3c2aea3306b2b4cdfcd6e973ed 20162 test_data_2.txt
0e59f09cf062e7799115f7c6e5434bd60f2b4dbcce749636acd1b3bb8e86f759 20162 test_data_3.txt
a95b7fd8a31786cb451321b341c723ee2bcfba97b8e3a6bdea987836cf387aaa 20162 test_data_4.txt
8acde969294d17f1ccc94206fbd7c3362bb0cecd0dace49bfc7abd374535a3e1 20162 test_data_5.txt
4ed955bcac3d023ea0ed0ad1522b0a3e9f40db1ab0d6e463d09b85546f1ac43b 20162 test_data_6.txt
0231f5226cfd8cf6c760b0ebd98a311af92162d16b9f0be2a342bad9e0bdc380 1061280 test_times_0.txt
d7da3c8d5b3a6f17dc01ae2618fbeca0ff8fb94cf16c9515cc03c6c62c4d1de8 110891 test_times_1.txt
288bfbbfa7baf47f047e079f6959a48637ebf4956eb487512f69cf79cc5f9999 110891 test_times_2.txt
843cbe2acf26f50f8af1dea5f6c9de9a2fbf31fb601795b2e09ec334060eb61b 110891 test_times_3.txt
799855977be3d7d006692eeb93be7d1e68c04467d96ac4c6c0275bbf1258b953 110891 test_times_4.txt
82e60de82d3848810ba6df6ceb1f6609a41cc180f438ee7578e8e4b4f5f07641 110891 test_times_5.txt
39f747cb4436f5e43ef320889a5157b8d07ff72b15f908393d723b615475e8a8 110891 test_times_6.txt
8be478daea3bfaac7f3b3af3d94dcc80206fb0b996ad0ca53bed8030e04bacca 1254240 training_data.txt
"""
            ),
        ),
        Dataset(
            "tom_door_2013_min",
            description=(
                "an older door, 1 week of training and 3 test days, time relative to the start "
                "(FreMEn, T-RO 2017)"
            ),
            upstream=(
                "https://raw.githubusercontent.com/gestom/hypertime-RAL/"
                "834254cb58d926a5cd1e40f6a9cc0e3fb0f898fe/fremen_basic/data/tom_door_2013_min"
            ),
            files=parse_manifest(
                """
567c391e3bdd84a50aa7cd91cc76393fff671b7fae70db5654a0c520a90cf04e 20160 test_data_0.txt
de2849312354f0cc0c80116dd0565f37c8f4850d37b0f3ceeb89bcbf5ca011a6 2880 test_data_1.txt
bb0ef6375c5c8b0c4a79839e6d36c661286b4e025dfe299cacdba3fb7311e29b 2880 test_data_2.txt
e2ba302daa313e4f883ff820a07afb9b0bfdc3873adb9713322c15803fee0c8f 2880 test_data_3.txt
e20cb20fc865fadd5a5f0c3b36dd75ba2dd53a05cb5e6ed0617cf5125970cf19 68706 test_times_0.txt
62b786e1d1d795619411b097da72a840bd4f35461c97c27b9d0ff7a6848fc54b 10080 test_times_1.txt
c88f2ced60a150fc1a32632d2fb2cb401b71eec5e473ee3dbc03886a5a6d297e 10080 test_times_2.txt
5c79144239f22ffdd663ae656cb6e69cdb9f58fac1ece1f463eb4ea40b280f45 11520 test_times_3.txt
265b12ba34bb470aa6fefe52af45311b725211df1541934cfbc037c0f2769d89 114791 training_all.txt
d759fc8ce2b8e33afca736382f488d1e6031fd45158b33f9ccd4cf88e978ba25 88871 training_data.txt
"""
            ),
        ),
        Dataset(
            "witham_velocity",
            description=(
                "robot speed on one 3 m edge of the Witham Wharf office, Jul-Sep 2014: 800 "
                "training and 101 + 87 test samples (RA-L 2019)"
            ),
            upstream=None,
            files=parse_manifest(
                """
7f4c1b7e5bb7bffa07dc3f9c405cac2afe5dce7e2b4e84822f2ca160c8a47606 7113 test_data_0.txt
20176fd61a3c34b40404cbc68aad85b30cf8e600110bab64e3f56c39e148cac9 896 test_data_1.txt
39a98c6f7971745be73cc937146556c33a689da193a884545f6c245d82485dcb 778 test_data_2.txt
aa580d48f7d181b1a8b8289d1f1a13575b859f3ec2c29fbe4d95768996869734 8800 test_times_0.txt
720defed572b77cc8869fd1968184528ff4fea2396b5df1bdbbd0a49ab9e7456 1111 test_times_1.txt
7a75f2e81bc24829a6c60bb00e74d250ff05bc8281c18c536dc8e0177790be31 957 test_times_2.txt
9ccfa8f80e0faf6485db98fcc4a572273b1958d418237ed9ab3119ef024e011e 19615 training.dat
dab13b4fb286a29266d565edddd3061f6599036b1f740b9d3720d82e09e38b5b 15913 training_data.txt
"""
            ),
        ),
        Dataset(
            "witham_wharf_edges",
            description=(
                "traversal attempts (time, duration, success) on the 62 directed edges of the "
                "Witham Wharf office map, Jul-Sep 2014 (Fentanes et al., ICRA 2015)"
            ),
            upstream=None,
            files=parse_manifest(
                """
6fce67ebddee9f7b6740c8354b28954718e9eae1223d50350e31f7678d9934e0 15580 Aisle1_Aisle2.data
a2e46c7f167beef15009b3b007718116e4a01eb565eccd2c11416485edf154c0 2387 Aisle1_Ramp2.data
4ae204efc39af78161f5e0f5e0854c5732aa7658ada8aea98f9f8fbefcbd0b11 243 Aisle2_Aisle1.data
abb9c75a2acdcd6670edcc16081d8e7a9ca69a68566c81b114f450f9e02eb29f 16122 Aisle2_Ramp2.data
203c665a49c80674e3ea5bb419a33e41672c4af6409776a2c6ca2581d40b9eac 62478 ChargingPoint_Station.data
c635a2bd6103e2697fe0a14c13c4a6ba1e23ef15c22eeeea75d4cf930a209de1 132 GroundCentral_Kitchen.data
fe8eb4925cba40761455417a8c89810d66df58f4d31ca62719eae61380e1b41d 4324 GroundCentral_Ramp2.data
f42a0c6deeecf165703f74c129bbe7237c283d621854ed82239035488175b03b 365 GroundCentral_Sofas.data
10abec8829dd78d0b63da9ccdfb10b2f20588a8f3c767eb09bf27279f34dc678 23 GroundCentral_WayPoint3.data
ac3b50aa6fec8cf292127f773dc172f20bb054de5ccd51431a906e76635afb65 418 GroundCentral_WayPoint4.data
f76bc59fdd6ad4fae36668a6fd58a560cd6f6a59fad58c4dbe364524e915a42f 869 Kitchen_GroundCentral.data
72d1ee1512a03de32cd5bed99a523b081c0d71ff86bf26d73e68a71956d188ad 15111 Kitchen_Ramp2.data
7de6a266cc70adbee8c9159fcc4f3cbdf3cdd30004a24cc548b011493596a842 935 Kitchen_Sofas.data
478a46573d467d1b207b3afe964161f8305d2a4c6fac6c7a8013b048639de3fe 22 Kitchen_WayPoint3.data
b45fb6f53ea4deb1e50bfc731b2e9cf7f8eaf8ec2375e3b47a57f87f1d1514fa 16605 LabCentral_LabDesk.data
567075fd768be505badd6b1876dff5605683edc4b3d2b70f2716ea1d8e6e4a8e 5550 LabCentral_LabDoor1.data
9c4f769655e45860440c6a48d9455ffd4756b52efe98840a53d1c26af785c389 2413 LabCentral_Station.data
9be9ed1cf0ebe821cc3815fffcd22d8c9c1eb7463a6b589437d8d350bb6e5cca 290 LabDesk_LabCentral.data
6f48f530b9ac51e6636e4ec73442affc1fa59024929e7d7558a7236e371dfdf3 21188 LabDesk_LabDoor1.data
d0ec0cabb9ca21cd158a1e02a5bf469ffad03e26c68562b06e1c9075ecad25fb 19130 LabDesk_Station.data
b10b60a65fe26edc25bb12933a34ffc4176bca23f8cc77a47f1cbd097fa34e0b 8104 LabDoor1_LabCentral.data
43c953541579d868560bca0f8120e6c79d949b78a4652fa76d70d152a2538031 36308 LabDoor1_LabDesk.data
0519dbfc254e71760cc2fd649b39920390f0c1f04a70330c3d87e3f3c35d72f1 108100 LabDoor1_LabDoor2.data
166290fcb70432b8f72b7b8f9e9c4379bff7b03e02841379fba6b2e6e400a020 2827 LabDoor1_Station.data
597bfac752edae6b93314f26c990fdecf552b2ada6799371d62aa2eef51a9760 20354 LabDoor2_LabDoor1.data
9e4594cc7f370ad12050fe1ac54946b2c6e7042db2087f3bf2667aa38aed3921 2626 LabDoor2_Printer.data
c11241727c64176ea7bf6a8628ceee250f391cd9bc184f050e4f21e0d7ec9860 18533 LabDoor2_WayPoint1.data
4003a7249cd118ed73372c1b8dd9c51174ab7487f05b9be4c4327381554d1b40 15273 LabDoor2_WayPoint2.data
7a534ec8e32cf7d47dc8f41789b7465b30fd60d408a4ef5afa8eb0b954eb97b5 20531 Printer_LabDoor2.data
c0ab5fd225e54114fc49bb2189551c75178f48b8a0446804fe5b7adee77d0e14 6224 Printer_Ramp1.data
05e754cc97061cfd92339a3ba694730066c4ce5baf655f86a29222293a9144f1 89 Printer_WayPoint1.data
b7f818579668499636957feae6aef5dd318a87e87c26fbf050048713bf53de0a 23976 Ramp1_Printer.data
6a8f6a78baff7ab44a85324a61ad4183cb5adf1dbc4ecd0ef42bcfbf248dba62 23125 Ramp1_Ramp2.data
821bf377038c66a9318d8eb3d6a37dce33351ecc1c569ec242b8cd4c4709b69f 22 Ramp1_WayPoint2.data
4b5844ef65e0491d441cd569615e0fafa0fc0df603917a61c5026346e2e8cce8 17516 Ramp2_Aisle1.data
1cdb76b62dbf8d8de40c6cb86956722a6f6f00160d1fcb0997eebe84c89e4da2 4524 Ramp2_Aisle2.data
a99b6aee6a559a6df99c3ee90def7060af1d156568f2136c6f826615a987c00e 3629 Ramp2_GroundCentral.data
8296e4b42517e0fc3ebb53b3df46e97b60a6490a3b76d4b8d708f9fddbcad127 2515 Ramp2_Kitchen.data
636198f78d407ce3bfcf810a1f9db125eaf88afe9f02df43879ab36a25c2010c 24257 Ramp2_Ramp1.data
0964fac0b06540190c6774c23a09e8e091666875a8b9975169c24689da9e6198 2555 Ramp2_Sofas.data
608f736a65609ca838060ea464f2682805e4339e1d8af40ab9b1fc049f3fff27 20497 Ramp2_WayPoint4.data
e1ff830c6f0d2748c627bc670ead393ea42dfa35f92af61a17b067a14b89d665 160 Sofas_GroundCentral.data
20763b7b2346eccc71f8650d2232416de296814623b076e98fde5bc6616ffe7b 136 Sofas_Kitchen.data
1e0035c15146bda136c8527c7dcaf2f1ca26ca585d9ed2dbdd786d3c8b44da66 1080 Sofas_Ramp2.data
af0c62afd9b40ff6b9e1459e2496d7e44d0993d988028adc935a7471df713271 14813 Sofas_WayPoint3.data
808c2a425d4cadf4e74758619f899f32b567d01460c0b77953b3f25f5dab372b 24559 Station_ChargingPoint.data
6f24577f2d83b46cdebeff5eb238945fd2ed837d781f155f64dadf0e5736c476 20325 Station_LabCentral.data
c664a6c31fe2dfe69c42c6db2d48d26dbfa0be584f028de8f7089a05f9eafc27 3177 Station_LabDesk.data
88aaeac2b30032c982e354af16d649ec962b01b91bf75dd7c847023b0bfcae05 10112 Station_LabDoor1.data
b92380c1991a5df018b85b423b65a67413ac49e9f24af3cfe1ab9832b3bc2c07 14545 WayPoint1_LabDoor2.data
0857056af8b1da91e4f3b92c8ddb57efc0fc9dadff9e5e6d6b096739d802a79a 3105 WayPoint1_Printer.data
c0be278cd129acda6bc675f9ee7d690daedd89963117f0712d1e37aed05d43c9 253 WayPoint2_LabDoor2.data
e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855 0 WayPoint2_Printer.data
10a662a421a14f30a01a0eb995048b8011df3ecdb4c33f6e99dccba402f5e2ee 21970 WayPoint2_Ramp1.data
f6b64c4d627725ea8916b46913ba6797f48bb1899861e17f230541728fbd8258 14942 WayPoint3_Kitchen.data
e78d130f4d0a86202f147e80df7950e4d362d474abb04dcbd3aa6ad472ce16e6 117 WayPoint3_Sofas.data
22ee1e363ebd36ddbbe46c8b576d279df8feb821d59f7074e3a27045055a82c5 23 WayPoint3_WayPoint4.data
85b9496bda537f8588c7201c5e8c5f244e1a8c772b96be066a6ac003f32f79b5 143 WayPoint4_GroundCentral.data
19868e42b747c229dce70b5ec8c993ab3525a0cd8e38f373e214d2f06fb8b523 166 WayPoint4_Kitchen.data
0661ddfe78b4fbd9b00a19e1c46e8f5ab6524d7eea34d1ddf685091b6553409e 791 WayPoint4_Ramp2.data
6b5cdc118421fe035516aaddd6c63008a75c01d01af6e653c1008cd1e0331c8f 13731 WayPoint4_Sofas.data
8ce3eaebb872476f0077d9a4bb94debd90000f8b6b5f0d93ac011dfe1a6551f7 298 WayPoint4_WayPoint3.data
d9030cc6b51c6fe812e2aa84acc2f3c5e2863d6f2acc67d06ed1d1cbefc6879e 1384 path0.txt
d9030cc6b51c6fe812e2aa84acc2f3c5e2863d6f2acc67d06ed1d1cbefc6879e 1384 path1.txt
e620310d14820e5f00e5dc52d13378ac42ee34abe5d75045fa9e3e3117e76c19 23 path_0.txt
de2ec15629c18570d1f98994e5c170b4eda74cc994c6aacbac2dedbcb5d1bd5c 17 path_1.txt
17326c97495d9571a9a54447dfb78511ca5187f174ab672c47fd27f232054810 40 path_2.txt
"""
            ),
        ),
        Dataset(
            "lincoln_pedestrians",
            description=(
                "people detected by a Velodyne at a T-junction of corridors over two days, June "
                "2017 (Vintr et al., ICRA 2019)"
            ),
            upstream=None,
            files=parse_manifest(
                """
52a93f5c48c1843f8d1b8049cd15047e1fb5f2d22f17fc0aed94296fd3d6a7a8 3827578 two_days.txt
"""
            ),
        ),
        Dataset(
            "activity_aruba",
            description=(
                "a person's room and activity per minute in the CASAS Aruba smart home, 12 weeks "
                "(Coppola et al., ECAI 2016; Cook, 2012)"
            ),
            upstream=None,
            files=parse_manifest(
                """
4058c72c120b00758db72195a4796331d442f4ebbbc692c025c22bf85eccfb98 243636 activity.min
c11258a1c56c59973c5e1a9953b6ea69dd93f5d5c23f99181fcf4ecfac7d4030 182 activity.names
918b4f71a60ec3230569169ef2ba2abca0638f24eb279d8b8b0fa486c546f50c 864 confusion.matrix
0bb4e655fc3d6ff7ce51e6e8437758e2571c77feb4cd6885f8a95ada597346d9 241920 location.min
4a0cbc239c3312499ca65ec9dff558005104fd1e216456a957c530c768377f85 115 location.names
"""
            ),
        ),
        Dataset(
            "activity_witham",
            description=(
                "room and activity per minute of people at the Witham Wharf office, 14 days "
                "(Coppola et al., ECAI 2016)"
            ),
            upstream=None,
            files=parse_manifest(
                """
d464f9b2984a469c876b41a496b0d0ce0b5d3b75e7705950f116a0bf3a266611 40320 activity.min
8e1875d94d4c0d0f29151f4357f98929dd98b1dacb4f978766d177f0a97e46a4 78 activity.names
8251dedbccec6787189adbef7a0920cc1dc1455960dbf2c617b1b8d2e9637ccf 600 confusion.matrix
0cf9191fb1183f2a83d483be4968f15e69b2811e2b896a5412d8fea4ba2184a0 40320 location.min
3cef6f8911c2c8aef3e874352780474137c40f07778421d5a85f77ad79482cf8 110 location.names
"""
            ),
        ),
        Dataset(
            "brayford_presence",
            description=(
                "presence (0/1) of people at 8 places of an office every 10 minutes for 1 week"
            ),
            upstream=None,
            files=parse_manifest(
                """
efbe6f3519a33639ad7002454962302eb10f2aa353559d732666665f0b762554 2016 presence_0.txt
8d21954d222e75054d9670cebd99a8ef13e6b726e1639c77a7e550dbb4cdcacb 2016 presence_1.txt
aff1a2279689c175337267161af388cf1d6d4e413bd38e4be5e832a9d8442d5b 2016 presence_2.txt
fba8c19c3384bca8dff2ff309acb0745f809f6bd8f3d39482b8ed905b2218e66 2016 presence_3.txt
b1906b561b88197578a3af6e2bf4f775c434d3dbf39018be59a12dee66e86e9e 2016 presence_4.txt
3db9b39148b27decadb941002556890ea4618c1631ca19e86e41d1b44837c1c6 2016 presence_5.txt
26fb8254745db7e37877ee0b173bf264dc7becffca4b78ce4a2650dc75727b36 2016 presence_6.txt
8e1798723814c3e0873ce534d37ac605f5cdd7e0f39af33383b1e1c9c716e038 2016 presence_7.txt
"""
            ),
        ),
    ]
)
