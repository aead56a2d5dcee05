// An OpenIGTLink receiver for the tests (the library 3D Slicer and PLUS use):
// connects to nirtrack-igtl and prints every TRANSFORM and POINT message it
// gets, one line each, until COUNT messages or TIMEOUT_S.
//   igtl_client HOST PORT COUNT TIMEOUT_S [--get] [--garbage]
//   --get      first send a GET_TRANS request (a receiver may; it is ignored)
//   --garbage  first send 58 bytes that are no OpenIGTLink header (the bridge
//              must close this connection and keep serving the others)
// Lines: "TRANSFORM <device> <stamp_ns> <x> <y> <z> <r00> <r11> <r22>",
//        "POINT <device> <stamp_ns> <n> <name> <x> <y> <z> ...". Exit 0 when
// COUNT messages came, 1 otherwise (3 when the connection was closed).
#include <igtlClientSocket.h>
#include <igtlMessageHeader.h>
#include <igtlPointMessage.h>
#include <igtlTransformMessage.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

int main(int argc, char** argv) {
    if (argc < 5) {
        std::fprintf(stderr, "usage: igtl_client HOST PORT COUNT TIMEOUT_S [--get] [--garbage]\n");
        return 2;
    }
    const int port = std::atoi(argv[2]), want = std::atoi(argv[3]);
    const double timeout_s = std::atof(argv[4]);
    bool get = false, garbage = false;
    for (int i = 5; i < argc; ++i) {
        get |= std::strcmp(argv[i], "--get") == 0;
        garbage |= std::strcmp(argv[i], "--garbage") == 0;
    }
    igtl::ClientSocket::Pointer s = igtl::ClientSocket::New();
    const auto t0 = std::chrono::steady_clock::now();
    while (s->ConnectToServer(argv[1], port) != 0) {
        if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout_s) {
            std::fprintf(stderr, "igtl_client: cannot connect to %s:%d\n", argv[1], port);
            return 1;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    if (get) {
        igtl::GetTransformMessage::Pointer g = igtl::GetTransformMessage::New();  // header only
        g->SetDeviceName("Marker0ToNIRCam");
        g->Pack();
        s->Send(g->GetPackPointer(), g->GetPackSize());
    }
    if (garbage) {
        char junk[58];
        std::memset(junk, 0x7f, sizeof junk);
        s->Send(junk, sizeof junk);
    }
    s->SetReceiveTimeout(200);
    igtl::MessageHeader::Pointer header = igtl::MessageHeader::New();
    int got = 0;
    while (got < want &&
           std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < timeout_s) {
        header->InitPack();
        const int r = s->Receive(header->GetPackPointer(), header->GetPackSize());
        if (r == -1) continue;  // timeout
        if (r != header->GetPackSize()) {
            std::printf("CLOSED by the server after %d messages\n", got);
            return 3;
        }
        header->Unpack();
        igtl::TimeStamp::Pointer ts = igtl::TimeStamp::New();
        header->GetTimeStamp(ts);
        const unsigned long long stamp = ts->GetTimeStampInNanoseconds();
        const std::string type = header->GetDeviceType();
        if (type == "TRANSFORM") {
            igtl::TransformMessage::Pointer m = igtl::TransformMessage::New();
            m->SetMessageHeader(header);
            m->AllocatePack();
            s->Receive(m->GetPackBodyPointer(), m->GetPackBodySize());
            if (!(m->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) {
                std::printf("BAD TRANSFORM body (CRC)\n");
                return 1;
            }
            igtl::Matrix4x4 T;
            m->GetMatrix(T);
            std::printf("TRANSFORM %s %llu %.4f %.4f %.4f %.4f %.4f %.4f\n", m->GetDeviceName(), stamp,
                        T[0][3], T[1][3], T[2][3], T[0][0], T[1][1], T[2][2]);
        } else if (type == "POINT") {
            igtl::PointMessage::Pointer m = igtl::PointMessage::New();
            m->SetMessageHeader(header);
            m->AllocatePack();
            s->Receive(m->GetPackBodyPointer(), m->GetPackBodySize());
            if (!(m->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) {
                std::printf("BAD POINT body (CRC)\n");
                return 1;
            }
            std::printf("POINT %s %llu %d", m->GetDeviceName(), stamp, m->GetNumberOfPointElement());
            for (int k = 0; k < m->GetNumberOfPointElement(); ++k) {
                igtl::PointElement::Pointer e;
                m->GetPointElement(k, e);
                igtlFloat32 p[3];
                e->GetPosition(p);
                std::printf(" %s %.4f %.4f %.4f", e->GetName(), p[0], p[1], p[2]);
            }
            std::printf("\n");
        } else {
            std::printf("OTHER %s %s\n", type.c_str(), header->GetDeviceName());
            s->Skip(header->GetBodySizeToRead(), 0);
        }
        std::fflush(stdout);
        ++got;
    }
    s->CloseSocket();
    std::printf("igtl_client: %d of %d messages\n", got, want);
    return got >= want ? 0 : 1;
}
