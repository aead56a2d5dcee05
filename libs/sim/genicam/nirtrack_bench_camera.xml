<?xml version="1.0" encoding="utf-8"?>
<!--
  GenICam description of the nirtrack virtual-bench cameras, served by
  nirtrack-sim through Aravis's GigE Vision fake camera. Register addresses
  are those the Aravis fake camera implements (arvfakecamera.h); feature names
  follow SFNC, with the Basler-style aliases ExposureTimeAbs and GainRaw that
  the paper's acA2000-50gmNIR uses. Written for nirtrack; see
  docs/simulation.md.
-->
<RegisterDescription ModelName="nirtrack-bench" VendorName="nirtrack" StandardNameSpace="None"
  SchemaMajorVersion="1" SchemaMinorVersion="0" SchemaSubMinorVersion="1"
  MajorVersion="1" MinorVersion="0" SubMinorVersion="0" ToolTip="nirtrack virtual bench camera"
  ProductGuid="6c1f2a4e-3f0b-4f5e-9a51-2d0b7b1e0001" VersionGuid="6c1f2a4e-3f0b-4f5e-9a51-2d0b7b1e0002"
  xmlns="http://www.genicam.org/GenApi/Version_1_0"
  xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
  xsi:schemaLocation="http://www.genicam.org/GenApi/Version_1_0 GenApiSchema.xsd">

  <Category Name="Root" NameSpace="Standard">
    <pFeature>DeviceControl</pFeature>
    <pFeature>ImageFormatControl</pFeature>
    <pFeature>AcquisitionControl</pFeature>
    <pFeature>AnalogControl</pFeature>
    <pFeature>TransportLayerControl</pFeature>
  </Category>
  <Category Name="DeviceControl" NameSpace="Standard">
    <pFeature>DeviceVendorName</pFeature>
    <pFeature>DeviceModelName</pFeature>
    <pFeature>DeviceVersion</pFeature>
    <pFeature>DeviceManufacturerInfo</pFeature>
    <pFeature>DeviceID</pFeature>
  </Category>
  <StringReg Name="DeviceVendorName" NameSpace="Standard">
    <Description>Name of the manufacturer.</Description>
    <Address>0x48</Address>
    <Length>32</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
  </StringReg>
  <StringReg Name="DeviceModelName" NameSpace="Standard">
    <Description>Model of the camera (which real camera it models).</Description>
    <Address>0x68</Address>
    <Length>32</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
  </StringReg>
  <StringReg Name="DeviceVersion" NameSpace="Standard">
    <Description>Version of the device.</Description>
    <Address>0x88</Address>
    <Length>32</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
  </StringReg>
  <StringReg Name="DeviceManufacturerInfo" NameSpace="Standard">
    <Description>Scenario and seed the bench runs.</Description>
    <Address>0xa8</Address>
    <Length>48</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
  </StringReg>
  <StringReg Name="DeviceID" NameSpace="Standard">
    <Description>Serial number.</Description>
    <Address>0xd8</Address>
    <Length>16</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
  </StringReg>
  <Category Name="ImageFormatControl" NameSpace="Standard">
    <pFeature>SensorWidth</pFeature>
    <pFeature>SensorHeight</pFeature>
    <pFeature>OffsetX</pFeature>
    <pFeature>OffsetY</pFeature>
    <pFeature>Width</pFeature>
    <pFeature>Height</pFeature>
    <pFeature>BinningHorizontal</pFeature>
    <pFeature>BinningVertical</pFeature>
    <pFeature>PixelFormat</pFeature>
  </Category>
  <Integer Name="SensorWidth" NameSpace="Standard">
    <Description>Full sensor width, px.</Description>
    <pValue>SensorWidthRegister</pValue>
  </Integer>
  <IntReg Name="SensorWidthRegister" NameSpace="Custom">
    <Address>0x11c</Address>
    <Length>4</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Integer Name="SensorHeight" NameSpace="Standard">
    <Description>Full sensor height, px.</Description>
    <pValue>SensorHeightRegister</pValue>
  </Integer>
  <IntReg Name="SensorHeightRegister" NameSpace="Custom">
    <Address>0x118</Address>
    <Length>4</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Integer Name="OffsetX" NameSpace="Standard">
    <Description>Left edge of the region, px.</Description>
    <pValue>OffsetXRegister</pValue>
    <Min>0</Min>
    <pMax>SensorWidth</pMax>
  </Integer>
  <IntReg Name="OffsetXRegister" NameSpace="Custom">
    <Address>0x130</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Integer Name="OffsetY" NameSpace="Standard">
    <Description>Top edge of the region, px.</Description>
    <pValue>OffsetYRegister</pValue>
    <Min>0</Min>
    <pMax>SensorHeight</pMax>
  </Integer>
  <IntReg Name="OffsetYRegister" NameSpace="Custom">
    <Address>0x134</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Integer Name="Width" NameSpace="Standard">
    <Description>Width of the image, px.</Description>
    <pValue>WidthRegister</pValue>
    <Min>1</Min>
    <pMax>SensorWidth</pMax>
  </Integer>
  <IntReg Name="WidthRegister" NameSpace="Custom">
    <Address>0x100</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Integer Name="Height" NameSpace="Standard">
    <Description>Height of the image, px.</Description>
    <pValue>HeightRegister</pValue>
    <Min>1</Min>
    <pMax>SensorHeight</pMax>
  </Integer>
  <IntReg Name="HeightRegister" NameSpace="Custom">
    <Address>0x104</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Integer Name="BinningHorizontal" NameSpace="Standard">
    <Description>Horizontal binning (not supported: 1).</Description>
    <pValue>BinningHorizontalRegister</pValue>
    <Min>1</Min>
    <Max>1</Max>
  </Integer>
  <IntReg Name="BinningHorizontalRegister" NameSpace="Custom">
    <Address>0x108</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Integer Name="BinningVertical" NameSpace="Standard">
    <Description>Vertical binning (not supported: 1).</Description>
    <pValue>BinningVerticalRegister</pValue>
    <Min>1</Min>
    <Max>1</Max>
  </Integer>
  <IntReg Name="BinningVerticalRegister" NameSpace="Custom">
    <Address>0x10c</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Enumeration Name="PixelFormat" NameSpace="Standard">
    <Description>Pixel format.</Description>
    <EnumEntry Name="Mono8" NameSpace="Standard">
      <Value>17301505</Value>
    </EnumEntry>
    <EnumEntry Name="Mono12" NameSpace="Standard">
      <Value>17825797</Value>
    </EnumEntry>
    <EnumEntry Name="Mono12Packed" NameSpace="Standard">
      <Value>17563654</Value>
    </EnumEntry>
    <EnumEntry Name="Mono12p" NameSpace="Standard">
      <Value>17563719</Value>
    </EnumEntry>
    <EnumEntry Name="Mono16" NameSpace="Standard">
      <Value>17825799</Value>
    </EnumEntry>
    <pValue>PixelFormatRegister</pValue>
  </Enumeration>
  <IntReg Name="PixelFormatRegister" NameSpace="Custom">
    <Address>0x128</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Category Name="AcquisitionControl" NameSpace="Standard">
    <pFeature>AcquisitionMode</pFeature>
    <pFeature>AcquisitionStart</pFeature>
    <pFeature>AcquisitionStop</pFeature>
    <pFeature>AcquisitionFrameRate</pFeature>
    <pFeature>TriggerSelector</pFeature>
    <pFeature>TriggerMode</pFeature>
    <pFeature>TriggerSource</pFeature>
    <pFeature>TriggerActivation</pFeature>
    <pFeature>TriggerSoftware</pFeature>
    <pFeature>ExposureTime</pFeature>
  </Category>
  <Command Name="AcquisitionStart" NameSpace="Standard">
    <Description>Start acquisition.</Description>
    <pValue>AcquisitionCommandRegister</pValue>
    <CommandValue>1</CommandValue>
  </Command>
  <Command Name="AcquisitionStop" NameSpace="Standard">
    <Description>Stop acquisition.</Description>
    <pValue>AcquisitionCommandRegister</pValue>
    <CommandValue>0</CommandValue>
  </Command>
  <IntReg Name="AcquisitionCommandRegister" NameSpace="Custom">
    <Address>0x124</Address>
    <Length>4</Length>
    <AccessMode>WO</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Enumeration Name="AcquisitionMode" NameSpace="Standard">
    <Description>Acquisition mode.</Description>
    <EnumEntry Name="Continuous" NameSpace="Standard">
      <Value>1</Value>
    </EnumEntry>
    <EnumEntry Name="SingleFrame" NameSpace="Standard">
      <Value>2</Value>
    </EnumEntry>
    <EnumEntry Name="MultiFrame" NameSpace="Standard">
      <Value>3</Value>
    </EnumEntry>
    <pValue>AcquisitionModeRegister</pValue>
  </Enumeration>
  <IntReg Name="AcquisitionModeRegister" NameSpace="Custom">
    <Address>0x12c</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Float Name="AcquisitionFrameRate" NameSpace="Standard">
    <Description>Frame rate in free-running mode, Hz.</Description>
    <pValue>AcquisitionFrameRateConverter</pValue>
    <Min>0.1</Min>
    <Max>1000.0</Max>
    <Unit>Hz</Unit>
  </Float>
  <Converter Name="AcquisitionFrameRateConverter" NameSpace="Custom">
    <FormulaTo>(1000000 / FROM)</FormulaTo>
    <FormulaFrom>(1000000 / TO)</FormulaFrom>
    <pValue>AcquisitionFramePeriod</pValue>
  </Converter>
  <Integer Name="AcquisitionFramePeriod" NameSpace="Custom">
    <Description>Frame period, us.</Description>
    <pValue>AcquisitionFramePeriodRegister</pValue>
    <Min>1000</Min>
    <Max>10000000</Max>
  </Integer>
  <IntReg Name="AcquisitionFramePeriodRegister" NameSpace="Custom">
    <Address>0x138</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Enumeration Name="TriggerSelector" NameSpace="Standard">
    <Description>Trigger to configure.</Description>
    <EnumEntry Name="FrameStart" NameSpace="Standard">
      <Value>0</Value>
    </EnumEntry>
    <EnumEntry Name="AcquisitionStart" NameSpace="Standard">
      <Value>1</Value>
    </EnumEntry>
    <pValue>TriggerSelectorInteger</pValue>
  </Enumeration>
  <Integer Name="TriggerSelectorInteger" NameSpace="Custom">
    <Value>0</Value>
  </Integer>
  <Enumeration Name="TriggerMode" NameSpace="Standard">
    <Description>Whether the selected trigger is active.</Description>
    <EnumEntry Name="Off" NameSpace="Standard">
      <Value>0</Value>
    </EnumEntry>
    <EnumEntry Name="On" NameSpace="Standard">
      <Value>1</Value>
    </EnumEntry>
    <pValue>TriggerModeRegister</pValue>
  </Enumeration>
  <IntReg Name="TriggerModeRegister" NameSpace="Custom">
    <Address>0x300</Address>
    <pIndex Offset="0x20">TriggerSelectorInteger</pIndex>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Enumeration Name="TriggerSource" NameSpace="Standard">
    <Description>Source of the trigger (Line0: the bench's sync line).</Description>
    <EnumEntry Name="Line0" NameSpace="Standard">
      <Value>0</Value>
    </EnumEntry>
    <EnumEntry Name="Software" NameSpace="Standard">
      <Value>1</Value>
    </EnumEntry>
    <pValue>TriggerSourceRegister</pValue>
  </Enumeration>
  <IntReg Name="TriggerSourceRegister" NameSpace="Custom">
    <Address>0x304</Address>
    <pIndex Offset="0x20">TriggerSelectorInteger</pIndex>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Enumeration Name="TriggerActivation" NameSpace="Standard">
    <Description>Trigger edge.</Description>
    <EnumEntry Name="RisingEdge" NameSpace="Standard">
      <Value>0</Value>
    </EnumEntry>
    <pValue>TriggerActivationRegister</pValue>
  </Enumeration>
  <IntReg Name="TriggerActivationRegister" NameSpace="Custom">
    <Address>0x308</Address>
    <pIndex Offset="0x20">TriggerSelectorInteger</pIndex>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Command Name="TriggerSoftware" NameSpace="Standard">
    <Description>Software trigger (TriggerSource = Software).</Description>
    <pValue>TriggerSoftwareCommandRegister</pValue>
    <CommandValue>1</CommandValue>
  </Command>
  <IntReg Name="TriggerSoftwareCommandRegister" NameSpace="Custom">
    <Address>0x30c</Address>
    <Length>4</Length>
    <AccessMode>WO</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Float Name="ExposureTime" NameSpace="Standard">
    <Description>Exposure time, us (the paper: 50,000).</Description>
    <pValue>ExposureTimeConverter</pValue>
    <Min>10.0</Min>
    <Max>1000000.0</Max>
    <Unit>us</Unit>
  </Float>
  <Float Name="ExposureTimeAbs" NameSpace="Custom">
    <Description>Exposure time, us (Basler name).</Description>
    <pValue>ExposureTimeConverter</pValue>
    <Min>10.0</Min>
    <Max>1000000.0</Max>
    <Unit>us</Unit>
  </Float>
  <Converter Name="ExposureTimeConverter" NameSpace="Custom">
    <FormulaTo>FROM</FormulaTo>
    <FormulaFrom>TO</FormulaFrom>
    <pValue>ExposureTimeRegister</pValue>
  </Converter>
  <IntReg Name="ExposureTimeRegister" NameSpace="Custom">
    <Address>0x120</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Category Name="AnalogControl" NameSpace="Standard">
    <pFeature>Gain</pFeature>
    <pFeature>GainRaw</pFeature>
  </Category>
  <Float Name="Gain" NameSpace="Standard">
    <Description>Gain, raw units (the paper: 40).</Description>
    <pValue>GainConverter</pValue>
    <Min>0.0</Min>
    <Max>480.0</Max>
  </Float>
  <Converter Name="GainConverter" NameSpace="Custom">
    <FormulaTo>FROM</FormulaTo>
    <FormulaFrom>TO</FormulaFrom>
    <pValue>GainRawRegister</pValue>
  </Converter>
  <Integer Name="GainRaw" NameSpace="Standard">
    <Description>Gain, raw units (Basler name).</Description>
    <pValue>GainRawRegister</pValue>
    <Min>0</Min>
    <Max>480</Max>
  </Integer>
  <IntReg Name="GainRawRegister" NameSpace="Custom">
    <Address>0x110</Address>
    <Length>4</Length>
    <AccessMode>RW</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Category Name="TransportLayerControl" NameSpace="Standard">
    <pFeature>PayloadSize</pFeature>
    <pFeature>PtpStatus</pFeature>
  </Category>
  <IntSwissKnife Name="PayloadSize" NameSpace="Standard">
    <Description>Bytes per image.</Description>
    <pVariable Name="WIDTH">Width</pVariable>
    <pVariable Name="HEIGHT">Height</pVariable>
    <pVariable Name="PIXELFORMAT">PixelFormat</pVariable>
    <Formula>WIDTH * HEIGHT * ((PIXELFORMAT&gt;&gt;16)&amp;0xFF) / 8</Formula>
  </IntSwissKnife>
  <Enumeration Name="PtpStatus" NameSpace="Standard">
    <Description>IEEE 1588 state of the camera's clock: Slave when it follows the network's PTP master (its stamps are that clock's time), Disabled when it runs free.</Description>
    <EnumEntry Name="Disabled" NameSpace="Standard">
      <Value>0</Value>
    </EnumEntry>
    <EnumEntry Name="Slave" NameSpace="Standard">
      <Value>1</Value>
    </EnumEntry>
    <pValue>PtpStatusRegister</pValue>
  </Enumeration>
  <IntReg Name="PtpStatusRegister" NameSpace="Custom">
    <Address>0x400</Address>
    <Length>4</Length>
    <AccessMode>RO</AccessMode>
    <pPort>Device</pPort>
    <Sign>Unsigned</Sign>
    <Endianess>BigEndian</Endianess>
  </IntReg>
  <Integer Name="TLParamsLocked" NameSpace="Standard">
    <Visibility>Invisible</Visibility>
    <Value>0</Value>
    <Min>0</Min>
    <Max>1</Max>
  </Integer>
  <Port Name="Device" NameSpace="Standard">
  </Port>
</RegisterDescription>
